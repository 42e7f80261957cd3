//! The garments the project knows, and preparing one for the maps: fit the outfit to a body,
//! push it out of the skin, split it, and find each vertex's body sub-vertex.

use crate::body::SkinWeights;
use crate::body::{BodyModel, ShapedBody};
use crate::body::{BoneTransforms, skin_linear};
use crate::garment::BodySurface;
use crate::garment::CylinderFrame;
use crate::garment::GarmentKind;
use crate::garment::procedural::{self, ProceduralSpec};
use crate::garment::{Correspondence, CorrespondenceStats, correspond};
use crate::garment::{DEFAULT_THICKNESS_M, push_out};
use crate::garment::{Garment, Outfit};
use crate::rig::PosedSkeleton;
use crate::{Error, Result};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// A garment ready for mapping.
#[derive(Debug, Clone)]
pub struct PreparedGarment {
    /// The garment (a part of its outfit).
    pub garment: Garment,
    /// Rest-pose vertices on this body, pushed out of the skin.
    pub rest: Vec<Vec3>,
    /// Body sub-vertex of each vertex.
    pub correspondences: Vec<Correspondence>,
    /// How they were found.
    pub stats: CorrespondenceStats,
    /// Vertices that the push-out moved.
    pub pushed_out: usize,
    /// Skin weights of each vertex over the rig, blended from its binding's three body rows.
    pub skin: SkinWeights,
    /// Where it came from: the `.mhclo`, or the procedural family.
    pub source: PathBuf,
    /// Which UV layout its maps use.
    pub mapping: GarmentMapping,
    /// Parameters of a procedural garment.
    pub spec: Option<ProceduralSpec>,
    /// Body-mesh vertices its outfit hides (`delete_verts`; empty for procedural garments):
    /// renders and exports leave out the skin under the clothes.
    pub hidden_body: Vec<u32>,
}

impl PreparedGarment {
    /// The garment skinned through its binding (linear blend, the rows' own weights) onto a
    /// posed skeleton of `body`: the game-engine deformation and the simulator's attachments.
    pub fn skinned(&self, body: &ShapedBody, posed: &PosedSkeleton) -> Vec<Vec3> {
        let t = BoneTransforms::new(&body.skeleton, posed);
        let mut out = vec![Vec3::ZERO; self.rest.len()];
        skin_linear(&self.rest, None, &self.skin, 0, &t, &mut out, None);
        out
    }

    /// The game-engine baseline on one frame: the garment skinned through its binding onto
    /// `posed`, and its mean distance (m) from `simulated` (the same vertices, world frame).
    pub fn skinned_baseline(
        &self,
        body: &ShapedBody,
        posed: &PosedSkeleton,
        simulated: &[Vec3],
    ) -> (Vec<Vec3>, f32) {
        let skinned = self.skinned(body, posed);
        let sum: f64 = skinned
            .iter()
            .zip(simulated)
            .map(|(a, b)| a.distance(*b) as f64)
            .sum();
        let error = (sum / skinned.len().max(1) as f64) as f32;
        (skinned, error)
    }
}

/// The UV layout a garment's maps use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GarmentMapping {
    /// The body's UV chart, through correspondences (homotopic to the body).
    Body,
    /// The cylindrical UV of skirts and dresses.
    Cylinder(CylinderFrame),
}

/// Prepares the garments named by `spec`: a procedural name (`procedural/upper_017`), a real
/// garment (`outfit/part`), an outfit (all its garments), or an outfit's `.obj`/`.mhclo` path.
///
/// A style of the continuous space (`style/upper_test_0007`, see
/// [`style_space`](crate::garment::style_space)) is rebuilt from its name.
///
/// Also `real` (every outfit), `procedural` (the whole family), `procedural:N` (its first N
/// members of each kind), `styles:N` (the first N training styles of each kind),
/// `test-styles:N` (the first N held-out test styles of each kind), `all`, and
/// comma-separated lists of any of these (see [`expand_spec`]).
pub fn prepare(
    spec: &str,
    model: &BodyModel,
    body: &ShapedBody,
    surface: &BodySurface,
) -> Result<Vec<PreparedGarment>> {
    let mut out = Vec::new();
    for unit in expand_spec(spec)? {
        out.extend(prepare_unit(&unit, model, body, surface)?);
    }
    Ok(out)
}

/// The units a garment spec names, in order: each a procedural or style name, an outfit
/// (whose garments are simulated together), a garment of one, or a path. `real`, `all`,
/// `procedural[:N]`, `styles:[KIND:]N`, `test-styles:[KIND:]N` and comma-separated lists are
/// expanded.
pub fn expand_spec(spec: &str) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for s in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match s {
            "all" => out.extend(expand_spec("real,procedural")?),
            "real" => out.extend(crate::assets::outfit_names()),
            _ if s == "procedural" || s.starts_with("procedural:") => {
                let per_kind: usize = match s.strip_prefix("procedural:") {
                    Some(n) => n.parse().map_err(|_| {
                        Error::InvalidArgument(format!("`{s}`: expected procedural:N"))
                    })?,
                    None => usize::MAX,
                };
                for (name, _) in procedural::family() {
                    let index: usize = name
                        .rsplit('_')
                        .next()
                        .and_then(|i| i.parse().ok())
                        .unwrap_or(0);
                    if index < per_kind {
                        out.push(name);
                    }
                }
            }
            _ if s.starts_with("styles:") || s.starts_with("test-styles:") => {
                use crate::garment::style_space::{StyleSplit, style_name};
                let (split, n) = match s.strip_prefix("test-styles:") {
                    Some(n) => (StyleSplit::Test, n),
                    None => (StyleSplit::Train, &s["styles:".len()..]),
                };
                // `styles:N` takes N styles of every kind, `styles:KIND:N` of one kind (a
                // dataset part that adds sequences of the kind the others have fewest of).
                let bad = || {
                    Error::InvalidArgument(format!(
                        "`{s}`: expected styles:N, styles:KIND:N, test-styles:N or test-styles:KIND:N"
                    ))
                };
                let (kinds, n) = match n.split_once(':') {
                    Some((kind, n)) => (vec![GarmentKind::parse(kind)?], n),
                    None => (GarmentKind::ALL.to_vec(), n),
                };
                let n: usize = n.parse().map_err(|_| bad())?;
                for kind in kinds {
                    out.extend((0..n).map(|i| style_name(kind, split, i)));
                }
            }
            _ => out.push(s.to_string()),
        }
    }
    Ok(out)
}

/// Prepares one unit of [`expand_spec`].
fn prepare_unit(
    spec: &str,
    model: &BodyModel,
    body: &ShapedBody,
    surface: &BodySurface,
) -> Result<Vec<PreparedGarment>> {
    if spec.starts_with("style/") {
        let (name, p) = crate::garment::style_space::parse_style_name(spec)?;
        return Ok(vec![prepare_procedural(&name, &p, model, body, surface)?]);
    }
    if spec.starts_with("procedural/") {
        let (name, p) = procedural::family()
            .into_iter()
            .find(|(n, _)| n == spec)
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "unknown procedural garment `{spec}` (see `deepcloth garments --json`)"
                ))
            })?;
        return Ok(vec![prepare_procedural(&name, &p, model, body, surface)?]);
    }
    let (mhclo, part) = resolve_garment_spec(spec)?;
    prepare_outfit(&mhclo, part.as_deref(), model, body, surface)
}

/// Farther than this from the skin, a vertex does not cover the body.
const COVER_DISTANCE_M: f32 = 0.15;

fn check_covers_body(name: &str, source: &Path, corrs: &[Correspondence]) -> Result<()> {
    if corrs.iter().all(|c| c.distance.abs() > COVER_DISTANCE_M) {
        return Err(Error::InvalidArgument(format!(
            "{}: garment {name} covers no part of the body (every vertex is more than {} cm from the skin)",
            source.display(),
            COVER_DISTANCE_M * 100.0
        )));
    }
    Ok(())
}

/// Builds and prepares one procedural garment.
pub fn prepare_procedural(
    name: &str,
    spec: &ProceduralSpec,
    model: &BodyModel,
    body: &ShapedBody,
    surface: &BodySurface,
) -> Result<PreparedGarment> {
    let g = procedural::build(spec, model, body)?;
    let n = g.positions.len();
    let garment = Garment {
        name: name.to_string(),
        kind: spec.kind(),
        vertices: (0..n as u32).collect(),
        triangles: g.triangles,
        triangle_uvs: Vec::new(),
    };
    let (mapping, correspondences, stats) = map_garment(
        spec.kind(),
        name,
        Path::new(name),
        &g.positions,
        body,
        surface,
    )?;
    Ok(PreparedGarment {
        garment,
        rest: g.positions,
        correspondences,
        stats,
        pushed_out: 0,
        skin: g.skin,
        source: PathBuf::from(name),
        mapping,
        spec: Some(*spec),
        hidden_body: Vec::new(),
    })
}

/// How a garment of `kind` at `rest` (on `body`) is mapped: skirts on the cylinder (on the
/// body chart their cloth between the legs has no body under it), every other kind on the
/// body chart through its correspondences, which must cover the body (`name` and `source` go
/// into that error).
fn map_garment(
    kind: GarmentKind,
    name: &str,
    source: &Path,
    rest: &[Vec3],
    body: &ShapedBody,
    surface: &BodySurface,
) -> Result<(GarmentMapping, Vec<Correspondence>, CorrespondenceStats)> {
    if kind.uses_cylinder() {
        return Ok((
            GarmentMapping::Cylinder(CylinderFrame::for_body(body, rest)),
            Vec::new(),
            CorrespondenceStats::default(),
        ));
    }
    let (c, s) = correspond(surface, rest);
    check_covers_body(name, source, &c)?;
    Ok((GarmentMapping::Body, c, s))
}

/// Resolves `--garment`: `outfit/part`, `outfit` (all its garments), or a path to an outfit's
/// `.obj` or `.mhclo` (the other beside it), optionally followed by `/part` (`suit.mhclo/upper`).
/// Returns the `.mhclo` and an optional part filter.
pub fn resolve_garment_spec(spec: &str) -> Result<(PathBuf, Option<String>)> {
    let is_outfit_file = |p: &Path| p.extension().is_some_and(|e| e == "obj" || e == "mhclo");
    if let Some((file, part)) = spec.rsplit_once('/')
        && is_outfit_file(Path::new(file))
        && !part.is_empty()
        && !part.contains('.')
    {
        let (mhclo, _) = resolve_garment_spec(file)?;
        return Ok((mhclo, Some(part.to_string())));
    }
    let p = Path::new(spec);
    if is_outfit_file(p) {
        let mhclo = p.with_extension("mhclo");
        if !mhclo.exists() {
            return Err(Error::MissingAsset {
                path: mhclo,
                hint: "an outfit's .obj needs its .mhclo beside it".into(),
            });
        }
        return Ok((mhclo, None));
    }
    let (outfit, part) = match spec.split_once('/') {
        Some((o, part)) => (o, Some(part.to_string())),
        None => (spec, None),
    };
    let path = crate::assets::outfit_path(outfit);
    if !path.exists() {
        return Err(Error::InvalidArgument(format!(
            "unknown garment `{spec}`; known outfits: {} (see `deepcloth garments --json`)",
            crate::assets::outfit_names().join(", ")
        )));
    }
    Ok((path, part))
}

/// Skin weights of outfit vertices: the barycentric blend of their three bound rows' weights.
pub fn binding_skin_weights(outfit: &Outfit, model: &BodyModel, vertices: &[u32]) -> SkinWeights {
    blend_skin_weights(
        model,
        vertices.iter().map(|&v| outfit.binding_rows(v as usize)),
    )
}

/// Skin weights blended from bindings to three rows each: each row's weights times its
/// (non-negative) binding weight, normalised.
pub fn blend_skin_weights(
    model: &BodyModel,
    bindings: impl Iterator<Item = ([u32; 3], [f32; 3])>,
) -> SkinWeights {
    let w = &model.bundle().skin;
    let mut out = SkinWeights {
        offsets: vec![0],
        ..Default::default()
    };
    let mut acc: Vec<(u16, f32)> = Vec::new();
    for (rows, weights) in bindings {
        acc.clear();
        for k in 0..3 {
            let r = rows[k] as usize;
            for i in w.offsets[r] as usize..w.offsets[r + 1] as usize {
                let x = w.weights[i] * weights[k].max(0.0);
                match acc.iter_mut().find(|(b, _)| *b == w.bones[i]) {
                    Some(e) => e.1 += x,
                    None => acc.push((w.bones[i], x)),
                }
            }
        }
        let sum: f32 = acc.iter().map(|a| a.1).sum::<f32>().max(1e-12);
        for &(b, x) in &acc {
            out.bones.push(b);
            out.weights.push(x / sum);
        }
        out.offsets.push(out.bones.len() as u32);
    }
    out
}

/// Prepares a garment that has no artist mesh: one regenerated from a decoded or edited map
/// (`positions` and `triangles` on `body`, rest pose). Its correspondences are found afresh,
/// and its skin weights are those of the body under each vertex.
pub fn prepare_regenerated(
    name: &str,
    kind: GarmentKind,
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    model: &BodyModel,
    body: &ShapedBody,
    surface: &BodySurface,
) -> Result<PreparedGarment> {
    crate::mesh::validate_mesh(name, &positions, &triangles)?;
    let (correspondences, stats) = correspond(surface, &positions);
    check_covers_body(name, Path::new(name), &correspondences)?;
    let body_rows = model.mesh(crate::body::MeshId::Body).row_start;
    let skin = blend_skin_weights(
        model,
        correspondences.iter().map(|c| {
            let t = surface.triangles[c.triangle as usize];
            (
                t.map(|v| v + body_rows),
                c.bary.clamp(Vec3::ZERO, Vec3::ONE).to_array(),
            )
        }),
    );
    let mapping = if kind.uses_cylinder() {
        GarmentMapping::Cylinder(CylinderFrame::for_body(body, &positions))
    } else {
        GarmentMapping::Body
    };
    let n = positions.len() as u32;
    Ok(PreparedGarment {
        garment: Garment {
            name: name.to_string(),
            kind,
            vertices: (0..n).collect(),
            triangles,
            triangle_uvs: Vec::new(),
        },
        rest: positions,
        correspondences: if kind.uses_cylinder() {
            Vec::new()
        } else {
            correspondences
        },
        stats,
        pushed_out: 0,
        skin,
        source: PathBuf::from(name),
        mapping,
        spec: None,
        hidden_body: Vec::new(),
    })
}

/// Loads an outfit and prepares every garment of it (or only `part`) on `body`.
pub fn prepare_outfit(
    mhclo: &Path,
    part: Option<&str>,
    model: &BodyModel,
    body: &ShapedBody,
    surface: &BodySurface,
) -> Result<Vec<PreparedGarment>> {
    let outfit = Outfit::load(mhclo, model)?;
    let mut fitted = outfit.fit(body);
    let before = fitted.clone();
    push_out(surface, &mut fitted, DEFAULT_THICKNESS_M);
    let mut out = Vec::new();
    let garments = outfit.split_positions(body, &fitted);
    let hidden = hidden_under_each(
        &outfit.hidden_body_vertices(model),
        body.mesh_rest(crate::body::MeshId::Body),
        &garments,
        &fitted,
    );
    if let Some(p) = part
        && !garments.iter().any(|g| g.name.ends_with(&format!("/{p}")))
    {
        let names: Vec<&str> = garments.iter().map(|g| g.name.as_str()).collect();
        return Err(Error::InvalidArgument(format!(
            "outfit {} has no garment `{p}`; it has {}",
            outfit.name,
            names.join(", ")
        )));
    }
    for (g, hidden) in garments.into_iter().zip(hidden) {
        if part.is_some_and(|p| !g.name.ends_with(&format!("/{p}"))) {
            continue;
        }
        let rest: Vec<Vec3> = g.vertices.iter().map(|&v| fitted[v as usize]).collect();
        let pushed_out = g
            .vertices
            .iter()
            .filter(|&&v| fitted[v as usize] != before[v as usize])
            .count();
        if rest.is_empty() {
            return Err(Error::InvalidArgument(format!(
                "garment {} has no vertices",
                g.name
            )));
        }
        crate::mesh::validate_mesh(
            &format!("{} ({})", g.name, mhclo.display()),
            &rest,
            &g.triangles,
        )?;
        let (mapping, correspondences, stats) =
            map_garment(g.kind, &g.name, mhclo, &rest, body, surface)?;
        let skin = binding_skin_weights(&outfit, model, &g.vertices);
        out.push(PreparedGarment {
            garment: g,
            rest,
            correspondences,
            stats,
            pushed_out,
            skin,
            source: mhclo.to_path_buf(),
            mapping,
            spec: None,
            hidden_body: hidden,
        });
    }
    Ok(out)
}

/// The outfit's hidden body vertices `hidden` shared out between its `garments` (vertices at
/// `fitted`): each goes to the garment nearest it on the rest body `body_rest`, so that a
/// garment shown alone hides only the skin it covers, and the outfit's garments together hide
/// what the outfit does.
fn hidden_under_each(
    hidden: &[u32],
    body_rest: &[Vec3],
    garments: &[Garment],
    fitted: &[Vec3],
) -> Vec<Vec<u32>> {
    let trees: Vec<Option<crate::geometry::TriangleBvh>> = garments
        .iter()
        .map(|g| {
            let rest: Vec<Vec3> = g.vertices.iter().map(|&v| fitted[v as usize]).collect();
            (!g.triangles.is_empty())
                .then(|| crate::geometry::TriangleBvh::new(&rest, &g.triangles))
        })
        .collect();
    let mut out = vec![Vec::new(); garments.len()];
    for &v in hidden {
        let Some(p) = body_rest.get(v as usize) else {
            continue;
        };
        let nearest = trees
            .iter()
            .enumerate()
            .filter_map(|(k, t)| Some((k, t.as_ref()?.closest(*p)?.distance)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((k, _)) = nearest {
            out[k].push(v);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn style_specs_expand_to_each_kinds_train_or_test_styles() {
        let train = expand_spec("styles:2").unwrap();
        assert_eq!(train.len(), 2 * GarmentKind::ALL.len());
        assert!(train.iter().all(|n| n.contains("_train_")), "{train:?}");
        let test = expand_spec("test-styles:1,real").unwrap();
        assert!(test.iter().filter(|n| n.contains("_test_")).count() == GarmentKind::ALL.len());
        assert!(expand_spec("test-styles:x").is_err());
    }

    #[test]
    fn a_kinded_style_spec_expands_to_that_kinds_styles_only() {
        let skirts = expand_spec("styles:skirt:3").unwrap();
        assert_eq!(
            skirts,
            [
                "style/skirt_train_0000",
                "style/skirt_train_0001",
                "style/skirt_train_0002"
            ]
        );
        // The same names as the skirts `styles:N` gives, so both recipes name the same garments.
        let all = expand_spec("styles:3").unwrap();
        assert!(skirts.iter().all(|n| all.contains(n)));
        assert_eq!(
            expand_spec("test-styles:upper:1").unwrap(),
            ["style/upper_test_0000"]
        );
        assert!(expand_spec("styles:coat:3").is_err());
        assert!(expand_spec("styles:skirt:x").is_err());
    }
}
