//! The procedural garment family (training variety and editing targets): real meshes cut from
//! MakeHuman's `helper-tights` (tops, pants, shorts, jumpsuits) and `helper-skirt` (skirts) by
//! parameters, offset outwards for looseness. Cuts follow mesh triangles, so boundaries are real
//! (a front opening is a gap in the mesh). Counts are fixed: 200 tops, 100 pants and shorts, 50
//! skirts, 20 jumpsuits, each drawn from a seeded generator with its parameters recorded.

use crate::body::SkinWeights;
use crate::body::{BodyModel, MeshId, ShapedBody};
use crate::garment::GarmentKind;
use crate::mesh::{validate_mesh, vertex_normals};
use crate::{Error, Result};
use glam::Vec3;
use rand::{Rng, SeedableRng};

/// Parameters of one procedural garment. The style fields (`sleeve_ease` and after) default
/// to zero, the fixed family's shape, and are left out of its records when zero.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ProceduralSpec {
    /// A top.
    Upper {
        /// Sleeve length: 0 none, 1 to the wrist.
        sleeve: f32,
        /// Hem height: 0 below the hips, 1 cropped at the chest.
        hem: f32,
        /// Front opening gap, metres (none: closed).
        opening: Option<f32>,
        /// Offset from the tights along their normals, metres.
        looseness: f32,
        /// Extra offset of the sleeves, metres (wide sleeves).
        #[serde(default, skip_serializing_if = "is_zero")]
        sleeve_ease: f32,
        /// Depth of the front neckline below the collar line at the centre, metres.
        #[serde(default, skip_serializing_if = "is_zero")]
        neckline: f32,
        /// Extra offset growing from the waist down to the hem, metres at the hips (A-line).
        #[serde(default, skip_serializing_if = "is_zero")]
        hem_flare: f32,
    },
    /// Pants or shorts.
    Pants {
        /// Leg length: 0.2 short shorts, 1 to the ankle.
        leg: f32,
        /// Offset from the tights, metres.
        looseness: f32,
        /// Extra offset growing down the leg, metres at the ankle (flared legs).
        #[serde(default, skip_serializing_if = "is_zero")]
        leg_flare: f32,
        /// Waistband height above the waist line, metres (negative: low rise).
        #[serde(default, skip_serializing_if = "is_zero")]
        rise: f32,
    },
    /// A skirt.
    Skirt {
        /// Length: 0.25 to 1 of `helper-skirt`.
        length: f32,
        /// Flare: 0 straight to 1.
        flare: f32,
        /// Waistband drop below the top of `helper-skirt`, metres.
        #[serde(default, skip_serializing_if = "is_zero")]
        drop: f32,
    },
    /// A jumpsuit.
    Jumpsuit {
        /// Sleeve length as for a top.
        sleeve: f32,
        /// Leg length as for pants.
        leg: f32,
        /// Offset from the tights, metres.
        looseness: f32,
        /// Front neckline depth as for a top, metres.
        #[serde(default, skip_serializing_if = "is_zero")]
        neckline: f32,
        /// Extra offset growing down the leg, as for pants.
        #[serde(default, skip_serializing_if = "is_zero")]
        leg_flare: f32,
    },
}

fn is_zero(x: &f32) -> bool {
    *x == 0.0
}

impl ProceduralSpec {
    /// The garment kind.
    pub fn kind(&self) -> GarmentKind {
        match self {
            ProceduralSpec::Upper { .. } => GarmentKind::Upper,
            ProceduralSpec::Pants { .. } => GarmentKind::Lower,
            ProceduralSpec::Skirt { .. } => GarmentKind::Skirt,
            ProceduralSpec::Jumpsuit { .. } => GarmentKind::Jumpsuit,
        }
    }
}

/// Seed of the family.
pub const FAMILY_SEED: u64 = 2022;
/// Members per kind: tops, pants and shorts, skirts, jumpsuits.
pub const FAMILY_COUNTS: [usize; 4] = [200, 100, 50, 20];

/// The whole family, `(name, spec)`, names like `procedural/upper_017`.
pub fn family() -> Vec<(String, ProceduralSpec)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(FAMILY_SEED);
    let mut out = Vec::new();
    for i in 0..FAMILY_COUNTS[0] {
        let opening = (i % 3 == 0).then(|| rng.random_range(0.01..0.06));
        let spec = ProceduralSpec::Upper {
            sleeve: rng.random_range(0.0..1.0),
            hem: rng.random_range(0.0..0.8),
            opening,
            looseness: rng.random_range(0.003..0.03),
            sleeve_ease: 0.0,
            neckline: 0.0,
            hem_flare: 0.0,
        };
        out.push((format!("procedural/upper_{i:03}"), spec));
    }
    for i in 0..FAMILY_COUNTS[1] {
        out.push((
            format!("procedural/pants_{i:03}"),
            ProceduralSpec::Pants {
                leg: rng.random_range(0.2..1.0),
                looseness: rng.random_range(0.003..0.03),
                leg_flare: 0.0,
                rise: 0.0,
            },
        ));
    }
    for i in 0..FAMILY_COUNTS[2] {
        out.push((
            format!("procedural/skirt_{i:03}"),
            ProceduralSpec::Skirt {
                length: rng.random_range(0.25..1.0),
                flare: rng.random_range(0.0..1.0),
                drop: 0.0,
            },
        ));
    }
    for i in 0..FAMILY_COUNTS[3] {
        let spec = ProceduralSpec::Jumpsuit {
            sleeve: rng.random_range(0.0..1.0),
            leg: rng.random_range(0.3..1.0),
            looseness: rng.random_range(0.003..0.02),
            neckline: 0.0,
            leg_flare: 0.0,
        };
        out.push((format!("procedural/jumpsuit_{i:03}"), spec));
    }
    out
}

/// A built procedural garment (rest pose on the given body).
#[derive(Debug, Clone)]
pub struct ProceduralGarment {
    /// Vertices.
    pub positions: Vec<Vec3>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Skin weights (those of the helper rows it was cut from).
    pub skin: SkinWeights,
}

#[derive(Clone, Copy, PartialEq)]
enum Region {
    Torso,
    Arm,
    Leg,
    Other,
}

/// Position along a two-segment chain a→b→c, 0 at a, 1 at c.
fn chain_param(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let seg = |p: Vec3, a: Vec3, b: Vec3| {
        let t = ((p - a).dot(b - a) / (b - a).length_squared().max(1e-12)).clamp(0.0, 1.0);
        (t, p.distance(a + (b - a) * t))
    };
    let (l1, l2) = (a.distance(b), b.distance(c));
    let ((t1, d1), (t2, d2)) = (seg(p, a, b), seg(p, b, c));
    if d1 <= d2 {
        t1 * l1 / (l1 + l2)
    } else {
        (l1 + t2 * l2) / (l1 + l2)
    }
}

/// Builds one member on `body`.
pub fn build(
    spec: &ProceduralSpec,
    model: &BodyModel,
    body: &ShapedBody,
) -> Result<ProceduralGarment> {
    let source = if matches!(spec, ProceduralSpec::Skirt { .. }) {
        MeshId::Skirt
    } else {
        MeshId::Tights
    };
    let mesh = model.mesh(source);
    let first = mesh.row_start as usize;
    let rest = body.mesh_rest(source);
    let normals = vertex_normals(rest, &mesh.triangles);
    let s = &body.skeleton;
    let joint = |n: &str| {
        s.bone(n)
            .map(|b| s.heads[b])
            .ok_or_else(|| Error::InvalidArgument(format!("rig has no bone {n}")))
    };
    let w = &model.bundle().skin;
    let region = |v: usize| {
        let r = first + v;
        let (a, b) = (w.offsets[r] as usize, w.offsets[r + 1] as usize);
        let dominant = (a..b)
            .max_by(|&i, &j| w.weights[i].total_cmp(&w.weights[j]))
            .map(|i| s.names[w.bones[i] as usize].as_str())
            .unwrap_or("");
        if dominant.contains("Arm")
            || dominant.contains("Hand")
            || dominant.contains("Finger")
            || dominant.contains("Thumb")
        {
            Region::Arm
        } else if dominant.contains("Leg") || dominant.contains("Foot") || dominant.contains("Toe")
        {
            Region::Leg
        } else if dominant.contains("Head") || dominant.contains("Neck") {
            Region::Other
        } else {
            Region::Torso
        }
    };
    let (hips, lower_back, spine, spine1, neck) = (
        joint("Hips")?,
        joint("LowerBack")?,
        joint("Spine")?,
        joint("Spine1")?,
        joint("Neck")?,
    );
    let waist = crate::garment::coverage::waist_height(lower_back.y, spine.y);
    let arm_t = |p: Vec3| {
        let side = if p.x >= 0.0 { "Left" } else { "Right" };
        Ok::<f32, Error>(chain_param(
            p,
            joint(&format!("{side}Arm"))?,
            joint(&format!("{side}ForeArm"))?,
            joint(&format!("{side}Hand"))?,
        ))
    };
    let leg_t = |p: Vec3| {
        let side = if p.x >= 0.0 { "Left" } else { "Right" };
        Ok::<f32, Error>(chain_param(
            p,
            joint(&format!("{side}UpLeg"))?,
            joint(&format!("{side}Leg"))?,
            joint(&format!("{side}Foot"))?,
        ))
    };
    let n = rest.len();
    let mut keep = vec![false; n];
    let mut offset = vec![0f32; n];
    let mut out_pos = rest.to_vec();
    // Each kept vertex moves `offset` along the tights' normal (skirts move radially instead).
    let ankle = joint("LeftFoot")?.y;
    let leg_down =
        |p: Vec3, flare: f32| flare * ((hips.y - p.y) / (hips.y - ankle).max(1e-3)).clamp(0.0, 1.0);
    match *spec {
        ProceduralSpec::Upper { .. } | ProceduralSpec::Jumpsuit { .. } => {
            // A jumpsuit is a top with no hem joined to pants.
            struct Top {
                sleeve: f32,
                hem_y: f32,
                opening: Option<f32>,
                looseness: f32,
                sleeve_ease: f32,
                neckline: f32,
                hem_flare: f32,
                leg: f32,
                leg_flare: f32,
                jumpsuit: bool,
            }
            let top = match *spec {
                ProceduralSpec::Upper {
                    sleeve,
                    hem,
                    opening,
                    looseness,
                    sleeve_ease,
                    neckline,
                    hem_flare,
                } => Top {
                    sleeve,
                    hem_y: (hips.y - 0.06) + hem * ((spine1.y - 0.02) - (hips.y - 0.06)),
                    opening,
                    looseness,
                    sleeve_ease,
                    neckline,
                    hem_flare,
                    leg: 0.0,
                    leg_flare: 0.0,
                    jumpsuit: false,
                },
                ProceduralSpec::Jumpsuit {
                    sleeve,
                    leg,
                    looseness,
                    neckline,
                    leg_flare,
                } => Top {
                    sleeve,
                    hem_y: f32::NEG_INFINITY,
                    opening: None,
                    looseness,
                    sleeve_ease: 0.0,
                    neckline,
                    hem_flare: 0.0,
                    leg,
                    leg_flare,
                    jumpsuit: true,
                },
                _ => unreachable!("matched above"),
            };
            for v in 0..n {
                let p = rest[v];
                // The front neckline: a scoop `neckline` deep at the centre, 12 cm wide.
                let collar = neck.y
                    - 0.02
                    - if p.z > hips.z {
                        top.neckline * (1.0 - p.x.abs() / 0.12).max(0.0)
                    } else {
                        0.0
                    };
                let (kept, extra) = match region(v) {
                    Region::Torso => (
                        p.y >= top.hem_y
                            && p.y <= collar
                            && !(top.opening.is_some_and(|g| {
                                p.z > hips.z && p.x.abs() < g * 0.5 && p.y > hips.y
                            })),
                        top.hem_flare * ((waist - p.y) / (waist - hips.y + 0.06)).clamp(0.0, 1.0),
                    ),
                    Region::Arm => (arm_t(p)? <= top.sleeve, top.sleeve_ease),
                    Region::Leg => (
                        top.jumpsuit && leg_t(p)? <= top.leg,
                        leg_down(p, top.leg_flare),
                    ),
                    Region::Other => (false, 0.0),
                };
                keep[v] = kept;
                offset[v] = top.looseness + extra;
            }
        }
        ProceduralSpec::Pants {
            leg,
            looseness,
            leg_flare,
            rise,
        } => {
            for v in 0..n {
                let p = rest[v];
                let (kept, extra) = match region(v) {
                    Region::Torso => (p.y <= waist + rise, 0.0),
                    Region::Leg => (leg_t(p)? <= leg, leg_down(p, leg_flare)),
                    _ => (false, 0.0),
                };
                keep[v] = kept;
                offset[v] = looseness + extra;
            }
        }
        ProceduralSpec::Skirt {
            length,
            flare,
            drop,
        } => {
            let (top, bottom) = rest
                .iter()
                .fold((f32::MIN, f32::MAX), |(t, b), p| (t.max(p.y), b.min(p.y)));
            let cut = top - length * (top - bottom);
            for v in 0..n {
                let p = rest[v];
                keep[v] = p.y >= cut && p.y <= top - drop;
                // Flare: outwards from the body's vertical axis, growing with depth below the top.
                let radial = Vec3::new(p.x - hips.x, 0.0, p.z - hips.z).normalize_or_zero();
                out_pos[v] = p + radial * (0.005 + flare * 0.3 * (top - p.y));
            }
        }
    }
    if !matches!(spec, ProceduralSpec::Skirt { .. }) {
        for v in 0..n {
            out_pos[v] = rest[v] + normals[v] * offset[v];
        }
    }
    // Triangles with every corner kept; then drop small islands the cut leaves.
    let tris: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&v| keep[v as usize]))
        .copied()
        .collect();
    let tris = largest_pieces(&tris, n);
    let mut index = vec![u32::MAX; n];
    let mut positions = Vec::new();
    let mut skin = SkinWeights {
        offsets: vec![0],
        ..Default::default()
    };
    let mut triangles = Vec::with_capacity(tris.len());
    for t in &tris {
        triangles.push(t.map(|v| {
            if index[v as usize] == u32::MAX {
                index[v as usize] = positions.len() as u32;
                positions.push(out_pos[v as usize]);
                let r = first + v as usize;
                for i in w.offsets[r] as usize..w.offsets[r + 1] as usize {
                    skin.bones.push(w.bones[i]);
                    skin.weights.push(w.weights[i]);
                }
                skin.offsets.push(skin.bones.len() as u32);
            }
            index[v as usize]
        }));
    }
    validate_mesh(&format!("{spec:?}"), &positions, &triangles)?;
    Ok(ProceduralGarment {
        positions,
        triangles,
        skin,
    })
}

/// Keeps the connected pieces that hold at least 5 % of the triangles.
fn largest_pieces(tris: &[[u32; 3]], n: usize) -> Vec<[u32; 3]> {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for t in tris {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
            if a != b {
                parent[a as usize] = b;
            }
        }
    }
    let roots: Vec<u32> = tris.iter().map(|t| find(&mut parent, t[0])).collect();
    let mut count = std::collections::HashMap::new();
    roots
        .iter()
        .for_each(|r| *count.entry(*r).or_insert(0usize) += 1);
    tris.iter()
        .zip(&roots)
        .filter(|(_, r)| count[r] * 20 >= tris.len())
        .map(|(t, _)| *t)
        .collect()
}
