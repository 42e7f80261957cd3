//! `deepcloth infer`: a garment's style from a posed, partial scan. The scan (OBJ through
//! `tobj`, glTF/GLB through `gltf`; only its points are used) and the body inside it (a shape
//! posed by a clip's frame) go to InferNet, which gives the latent in ParamNet's space; the
//! style parameters are printed, optionally edited along one component, and the rest-pose
//! garment decoded from them is regenerated on the body shape asked for and written as OBJ;
//! with `--animate CLIP --out-glb F` the runtime animates it over the clip (`infer_animate`).

use crate::cli::common::{clip_pose, read_clip, shaped_body};
use crate::cli::train::device;
use clap::Args;
use deepcloth::body::{MeshId, PosedBody, ShapedBody, SkinningMethod};
use deepcloth::dataset::{median_body_distance, scan_sample};
use deepcloth::error::Place;
use deepcloth::garment::GarmentKind;
use deepcloth::garment::RestMapper;
use deepcloth::io::{ObjMesh, write_obj};
use deepcloth::uv::MapResolution;
use deepcloth::{Error, Result};
use deepcloth_nets::StyleModel;
use deepcloth_nets::infernet_train::InferModel;
use glam::Vec3;
use std::path::{Path, PathBuf};

/// Arguments of `infer`.
#[derive(Debug, Args)]
pub struct InferArgs {
    /// The scan: an `.obj`, `.gltf` or `.glb` file (its points are used, in metres, Y up).
    #[arg(long)]
    pub scan: PathBuf,
    /// The clip the body inside the scan is posed by: a name in assets/poses or a BVH path.
    #[arg(long, conflicts_with = "body")]
    pub bvh: Option<String>,
    /// Or the posed body itself: an hm08 body mesh as `deepcloth body` writes it (its root frame
    /// is fitted to the torso).
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Its frame, 0-based.
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// The body's shape in the scan (MakeHuman macro parameters, e.g. `gender=0.2`).
    #[arg(long, default_value = "")]
    pub scan_shape: String,
    /// The shape to rebuild the garment on (default: the default shape).
    #[arg(long, default_value = "")]
    pub shape: String,
    /// Garment kind; inferred from where the scan lies on the body when absent.
    #[arg(long)]
    pub kind: Option<String>,
    /// InferNet's run folder (default: `assets/models/infernet_KIND`).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Edit the inferred style before rebuilding: `component=K,sigma=S`.
    #[arg(long)]
    pub edit: Option<String>,
    /// The rebuilt rest-pose garment, OBJ.
    #[arg(long)]
    pub out: PathBuf,
    /// Animate the rebuilt garment over this clip (a name in assets/poses or a BVH path) with
    /// the runtime: AnimNet from `--anim-model` where it takes the kind, skinning otherwise.
    #[arg(long, requires = "out_glb")]
    pub animate: Option<String>,
    /// The animation, `.glb`.
    #[arg(long, requires = "animate")]
    pub out_glb: Option<PathBuf>,
    /// Runtime frames to animate (30 fps; default: the whole clip).
    #[arg(long)]
    pub frames: Option<usize>,
    /// AnimNet's model folder for `--animate`.
    #[arg(long, value_delimiter = ',', default_value = crate::crowd::DEFAULT_ANIM_MODEL)]
    pub anim_model: Vec<PathBuf>,
    /// Print one JSON line.
    #[arg(long)]
    pub json: bool,
    /// Backend: flex or wgpu.
    #[arg(long, default_value = "flex")]
    pub device: String,
}

/// A scan as read: its points and, when it is a mesh, its triangles over them.
#[derive(Debug, Clone, Default)]
pub struct ScanInput {
    /// Points (vertices), metres.
    pub points: Vec<Vec3>,
    /// Triangles over `points` (empty for a point cloud).
    pub triangles: Vec<[u32; 3]>,
}

impl ScanInput {
    /// The points InferNet reads: `n` drawn area-weighted on the surface of a meshed scan (seeded,
    /// as training draws its scans, so a mesh's vertex density does not matter); for a point
    /// cloud its points, `n` of them drawn at random when it has more.
    pub fn sampled(&self, n: usize) -> Vec<Vec3> {
        use rand::SeedableRng;
        use rand::seq::SliceRandom;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let drawn = deepcloth::dataset::sample_surface(&self.points, &self.triangles, n, &mut rng);
        if !drawn.is_empty() {
            return drawn;
        }
        let mut points = self.points.clone();
        if points.len() > n {
            points.partial_shuffle(&mut rng, n);
            points.truncate(n);
        }
        points
    }
}

/// Reads a scan (its points and any triangles), refusing an empty file, a point that is not
/// finite or a triangle past the points.
pub fn read_scan(path: &Path) -> Result<ScanInput> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let scan = match ext.as_str() {
        "obj" => {
            let options = tobj::LoadOptions {
                triangulate: true,
                ..Default::default()
            };
            let (models, _) = tobj::load_obj(path, &options).map_err(|e| {
                Error::parse(path, Place::Whole, format!("not a readable OBJ: {e}"))
            })?;
            let mut scan = ScanInput::default();
            for m in &models {
                let base = scan.points.len() as u32;
                for t in m.mesh.indices.chunks_exact(3) {
                    scan.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
                }
                scan.points.extend(
                    m.mesh
                        .positions
                        .chunks_exact(3)
                        .map(|p| Vec3::new(p[0], p[1], p[2])),
                );
            }
            scan
        }
        "glb" | "gltf" => read_gltf_scan(path)?,
        _ => {
            return Err(Error::parse(
                path,
                Place::Whole,
                "a scan is an .obj, .gltf or .glb file",
            ));
        }
    };
    if scan.points.is_empty() {
        return Err(Error::parse(path, Place::Whole, "the scan has no points"));
    }
    if let Some(i) = scan.points.iter().position(|p| !p.is_finite()) {
        return Err(Error::parse(
            path,
            Place::Entry(format!("point {i}")),
            "a scan point is not finite",
        ));
    }
    let n = scan.points.len() as u32;
    if let Some(t) = scan
        .triangles
        .iter()
        .position(|t| t.iter().any(|&i| i >= n))
    {
        return Err(Error::parse(
            path,
            Place::Entry(format!("triangle {t}")),
            format!("a corner is past the scan's {n} points"),
        ));
    }
    Ok(scan)
}

/// Every mesh primitive's positions (through its nodes' transforms) and triangles of a
/// glTF/GLB file.
fn read_gltf_scan(path: &Path) -> Result<ScanInput> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let gltf = gltf::Gltf::from_slice(&bytes)
        .map_err(|e| Error::parse(path, Place::Whole, format!("not a readable glTF: {e}")))?;
    let blob = gltf.blob.clone();
    let mut out = ScanInput::default();
    for scene in gltf.scenes() {
        let mut stack: Vec<(gltf::Node, glam::Mat4)> =
            scene.nodes().map(|n| (n, glam::Mat4::IDENTITY)).collect();
        while let Some((node, parent)) = stack.pop() {
            let world = parent * glam::Mat4::from_cols_array_2d(&node.transform().matrix());
            if let Some(mesh) = node.mesh() {
                for prim in mesh.primitives() {
                    let reader = prim.reader(|b| match b.source() {
                        gltf::buffer::Source::Bin => blob.as_deref(),
                        gltf::buffer::Source::Uri(_) => None,
                    });
                    let Some(positions) = reader.read_positions() else {
                        return Err(Error::parse(
                            path,
                            Place::Whole,
                            "a primitive's positions are not in the file's binary chunk \
                             (use a .glb, or a .gltf with an embedded buffer)",
                        ));
                    };
                    let base = out.points.len() as u32;
                    out.points
                        .extend(positions.map(|p| world.transform_point3(Vec3::from(p))));
                    let count = out.points.len() as u32 - base;
                    if prim.mode() == gltf::mesh::Mode::Triangles {
                        let corners: Vec<u32> = match reader.read_indices() {
                            Some(i) => i.into_u32().collect(),
                            None => (0..count).collect(),
                        };
                        out.triangles.extend(
                            corners
                                .chunks_exact(3)
                                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
                        );
                    }
                }
            }
            stack.extend(node.children().map(|c| (c, world)));
        }
    }
    Ok(out)
}

/// The kind a scan is, from where its points lie about the body's root (root frame): a top
/// sits above the hips, trousers and skirts below them, a jumpsuit both; a skirt is told from
/// trousers by its points at mid-thigh height standing off the body (it spans the gap between
/// the legs, trousers hug each leg).
pub fn infer_kind(scan: &[Vec3], body: &[Vec3]) -> GarmentKind {
    let n = scan.len().max(1) as f32;
    let above = scan.iter().filter(|p| p.y > 0.05).count() as f32 / n;
    let below = scan.iter().filter(|p| p.y < -0.15).count() as f32 / n;
    if above > 0.25 && below > 0.25 {
        return GarmentKind::Jumpsuit;
    }
    if above >= below {
        return GarmentKind::Upper;
    }
    let thigh: Vec<&Vec3> = scan.iter().filter(|p| p.y < -0.3 && p.y > -0.5).collect();
    let off = thigh
        .iter()
        .filter(|p| {
            body.iter()
                .map(|b| b.distance_squared(***p))
                .fold(f32::MAX, f32::min)
                > 0.06 * 0.06
        })
        .count();
    if !thigh.is_empty() && off as f32 > 0.3 * thigh.len() as f32 {
        GarmentKind::Skirt
    } else {
        GarmentKind::Lower
    }
}

/// `component=K,sigma=S`.
fn parse_edit(s: &str) -> Result<(usize, f32)> {
    let mut component = None;
    let mut sigma = None;
    for part in s.split(',') {
        match part.split_once('=') {
            Some(("component", v)) => component = v.trim().parse().ok(),
            Some(("sigma", v)) => sigma = v.trim().parse::<f32>().ok().filter(|x| x.is_finite()),
            _ => {}
        }
    }
    component
        .zip(sigma)
        .ok_or_else(|| Error::InvalidArgument(format!("--edit {s}: give component=K,sigma=S")))
}

/// The body of `shape`, and it posed by `frame` of clip `bvh`.
fn posed_body(shape: &str, bvh: &str, frame: usize) -> Result<(ShapedBody, PosedBody)> {
    let (_, body) = shaped_body(shape)?;
    let clip = read_clip(bvh)?;
    let (_, pose) = clip_pose(&clip, &body, frame)?;
    let posed = body.pose(&pose, SkinningMethod::Linear)?;
    Ok((body, posed))
}

/// A posed hm08 body mesh read from `path` (its first object, `deepcloth body`'s layout), its
/// root frame fitted to the torso of the body of `shape` at rest: the heading by a least-squares
/// rotation about +Y of the torso's vertices, the root moved with their centroid.
pub fn body_from_obj(path: &Path, shape: &str) -> Result<(ShapedBody, PosedBody)> {
    let (model, body) = shaped_body(shape)?;
    let obj = deepcloth::io::read_obj(path)?;
    let rest = body.mesh_rest(MeshId::Body);
    if obj.positions.len() < rest.len() {
        return Err(Error::parse(
            path,
            Place::Whole,
            format!(
                "{} vertices: not an hm08 body mesh ({} vertices, as `deepcloth body` writes)",
                obj.positions.len(),
                rest.len()
            ),
        ));
    }
    let posed = &obj.positions[..rest.len()];
    if let Some(i) = posed.iter().position(|p| !p.is_finite()) {
        return Err(Error::parse(
            path,
            Place::Line(0),
            format!("vertex {} is not finite", i + 1),
        ));
    }
    let root = body.skeleton.heads[body.skeleton.root()];
    let torso: Vec<usize> = (0..rest.len())
        .filter(|&i| {
            let d = rest[i] - root;
            d.y > -0.1 && d.y < 0.35 && d.x.abs() < 0.18
        })
        .collect();
    let centroid = |pts: &[Vec3]| torso.iter().map(|&i| pts[i]).sum::<Vec3>() / torso.len() as f32;
    let (ca, cb) = (centroid(rest), centroid(posed));
    let (mut sin, mut cos) = (0.0f32, 0.0f32);
    for &i in &torso {
        let (a, b) = (rest[i] - ca, posed[i] - cb);
        sin += b.x * a.z - b.z * a.x;
        cos += b.x * a.x + b.z * a.z;
    }
    let heading = glam::Quat::from_rotation_y(sin.atan2(cos));
    let mesh = model.mesh(MeshId::Body);
    let start = mesh.row_start as usize;
    let mut positions = body.rest.clone();
    positions[start..start + rest.len()].copy_from_slice(posed);
    let body_normals = deepcloth::mesh::vertex_normals(posed, &mesh.triangles);
    // A mesh carries no joints: the skeleton is the rest one carried by the fitted root frame.
    let posed_root = cb + heading * (root - ca);
    let mut pose = deepcloth::rig::Pose::rest(body.skeleton.len());
    pose.rotations[body.skeleton.root()] = heading;
    pose.root_translation = posed_root - root;
    let skeleton = body.skeleton.forward(&pose);
    Ok((
        body,
        PosedBody {
            positions,
            body_normals,
            skeleton,
            root: deepcloth::rig::RootFrame {
                rest_root: root,
                posed_root,
                heading,
            },
        },
    ))
}

/// The most the median scan point may lie from the body's surface, metres. On the synthetic
/// test scans of held-out styles and of the real outfits it is at most 9 cm, for the most
/// flared skirt (BENCHMARKS.md).
const MAX_MEDIAN_BODY_DISTANCE_M: f32 = 0.25;

/// Runs `infer`.
pub fn run(a: InferArgs) -> Result<()> {
    let device = device(&a.device)?;
    let scan_input = read_scan(&a.scan)?;
    // The shipped InferNets learned on area-weighted draws of this many points (a model drawn
    // otherwise gets its own count once it is known).
    let default_points = deepcloth_nets::infernet_train::ScanRecipe::default().points;
    let scan_world = scan_input.sampled(default_points);
    let (body, posed) = match (&a.bvh, &a.body) {
        (Some(bvh), None) => posed_body(&a.scan_shape, bvh, a.frame)?,
        (None, Some(obj)) => body_from_obj(obj, &a.scan_shape)?,
        _ => {
            return Err(Error::InvalidArgument(
                "give the body inside the scan: --bvh CLIP [--frame N] or --body body.obj".into(),
            ));
        }
    };
    let model = &body.model;
    let sample = scan_sample(&body, &posed, &scan_world);
    // A scan far from the body is not of a garment on it (wrong units, axes or clip frame).
    let body_pts = posed.mesh_positions(model, MeshId::Body);
    let far = sample.scan.iter().filter(|p| p.length() > 1.5).count();
    if far * 2 > sample.scan.len() || body_pts.is_empty() {
        return Err(Error::parse(
            &a.scan,
            Place::Whole,
            format!(
                "{far} of {} scan points are over 1.5 m from the body's root: is the scan in \
                 metres, Y up, and is the body posed by the scan's clip frame?",
                sample.scan.len()
            ),
        ));
    }
    // Nor is one that lies off the body's surface (a scan turned Z up lands beside the body,
    // within 1.5 m of its root).
    let off_body = median_body_distance(&sample.anchors);
    if off_body > MAX_MEDIAN_BODY_DISTANCE_M {
        return Err(Error::parse(
            &a.scan,
            Place::Whole,
            format!(
                "half of the scan's points lie over {:.0} cm from the body's surface (at most {:.0} \
                 cm fits a garment worn on it): is the scan in metres, Y up, and is the body \
                 posed by the scan's clip frame?",
                off_body * 100.0,
                MAX_MEDIAN_BODY_DISTANCE_M * 100.0
            ),
        ));
    }
    let kind = match &a.kind {
        Some(k) => GarmentKind::parse(k)?,
        None => infer_kind(&sample.scan, &sample.body),
    };
    let dir = a
        .model
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("assets/models/infernet_{}", kind.name())));
    let infer = InferModel::load(&dir, &device)?;
    if infer.run.data.kind != kind.name() {
        return Err(Error::InvalidArgument(format!(
            "{} infers {} garments, not {}",
            dir.display(),
            infer.run.data.kind,
            kind.name()
        )));
    }
    let (scan_world, sample) = match infer.run.scans.points {
        n if n == default_points => (scan_world, sample),
        n => {
            let drawn = scan_input.sampled(n);
            let sample = scan_sample(&body, &posed, &drawn);
            (drawn, sample)
        }
    };
    let style = StyleModel::load(&infer.run.style_model, &device)?;
    deepcloth_nets::infernet_train::check_style_model(
        &dir,
        &infer.run,
        &infer.run.style_model,
        &style,
    )?;
    let z = infer.latents(&[sample], &style)?.remove(0);
    let mut s = style.style(&z);
    let edit = a.edit.as_deref().map(parse_edit).transpose()?;
    // The garment is rebuilt from InferNet's latent itself (what `eval infernet` measures), an
    // edit moving it along one style component; through the style parameters alone it would
    // lose the part of the latent off the kept components.
    let mut latent = z.clone();
    if let Some((k, sigma)) = edit {
        if k >= s.len() {
            return Err(Error::InvalidArgument(format!(
                "--edit component={k}: the style model keeps {} components",
                s.len()
            )));
        }
        s[k] += sigma;
        latent = style.edited(&z, k, sigma)?;
    }
    let tensor = style.decode(&[latent])?.remove(0);
    let (model_b, target) = shaped_body(&a.shape)?;
    let mapper = RestMapper::new(&model_b, &target, MapResolution::from_texels(style.res())?)?;
    let mesh = mapper.regenerate(&tensor, style.encoding)?;
    if mesh.triangles.is_empty() {
        return Err(Error::InvalidArgument(
            "the decoded map covers no texel: nothing to rebuild".into(),
        ));
    }
    write_obj(
        &a.out,
        &[ObjMesh {
            name: kind.name(),
            positions: &mesh.positions,
            normals: Some(&mesh.normals),
            triangles: &mesh.triangles,
            uvs: None,
        }],
    )?;
    let animation = match (&a.animate, &a.out_glb) {
        (Some(clip), Some(glb)) => Some(crate::cli::infer_animate::animate(
            &model_b,
            &target,
            ("inferred", kind),
            mesh.positions.clone(),
            mesh.triangles.clone(),
            &crate::cli::infer_animate::AnimateRequest {
                clip,
                frames: a.frames,
                anim_model: &a.anim_model,
                out_glb: glb,
            },
        )?),
        _ => None,
    };
    let line = serde_json::json!({
        "animation": animation,
        "kind": kind.name(),
        "style": s,
        "edit": edit.map(|(k, sigma)| serde_json::json!({"component": k, "sigma": sigma})),
        "scan_points": scan_input.points.len(),
        "scan_triangles": scan_input.triangles.len(),
        "points_read": scan_world.len(),
        "median_body_distance_m": off_body,
        "vertices": mesh.positions.len(),
        "triangles": mesh.triangles.len(),
        "out": a.out.display().to_string(),
    });
    if a.json {
        say!("{line}");
    } else {
        say!(
            "{}: kind {}, style {:?}; wrote {} ({} vertices)",
            a.scan.display(),
            kind.name(),
            &s[..s.len().min(5)],
            a.out.display(),
            mesh.positions.len()
        );
        if let Some(anim) = &animation {
            say!(
                "animated {} frames ({}): wrote {}",
                anim["frames"],
                anim["deform"].as_str().unwrap_or(""),
                anim["glb"].as_str().unwrap_or("")
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_posed_body_mesh_gives_back_its_root_frame() {
        let (body, posed) = posed_body("", "01_01", 40).unwrap();
        let model = &body.model;
        let dir = std::env::temp_dir().join(format!("dc-infer-body-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("body.obj");
        write_obj(
            &path,
            &[ObjMesh {
                name: "body",
                positions: posed.mesh_positions(model, MeshId::Body),
                normals: None,
                triangles: &model.mesh(MeshId::Body).triangles,
                uvs: None,
            }],
        )
        .unwrap();
        let (_, fitted) = body_from_obj(&path, "").unwrap();
        let (a, b) = (posed.root, fitted.root);
        assert!(a.heading.angle_between(b.heading).to_degrees() < 3.0);
        assert!(
            a.posed_root.distance(b.posed_root) < 0.03,
            "{} {}",
            a.posed_root,
            b.posed_root
        );
        std::fs::write(&path, "v 0 0 0\n").unwrap();
        let err = body_from_obj(&path, "").unwrap_err().to_string();
        assert!(
            err.contains("body.obj") && err.contains("not an hm08 body"),
            "{err}"
        );
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn edits_parse_and_bad_ones_are_refused() {
        assert_eq!(parse_edit("component=2,sigma=-1.5").unwrap(), (2, -1.5));
        assert!(parse_edit("component=2").is_err());
        assert!(parse_edit("sigma=nan,component=1").is_err());
    }

    #[test]
    fn kinds_follow_where_the_points_lie() {
        // Two legs as columns of body points at x = ±0.1, from the hips down.
        let body: Vec<Vec3> = (0..60)
            .flat_map(|i| {
                let y = -0.1 - i as f32 * 0.012;
                [Vec3::new(0.1, y, 0.0), Vec3::new(-0.1, y, 0.0)]
            })
            .collect();
        let top: Vec<Vec3> = (0..100)
            .map(|i| Vec3::new(0.1, 0.1 + i as f32 * 0.004, 0.0))
            .collect();
        assert_eq!(infer_kind(&top, &body), GarmentKind::Upper);
        let legs: Vec<Vec3> = body.iter().map(|p| *p + Vec3::Z * 0.02).collect();
        assert_eq!(infer_kind(&legs, &body), GarmentKind::Lower);
        let skirt: Vec<Vec3> = (0..120)
            .map(|i| {
                Vec3::new(
                    -0.2 + (i % 40) as f32 * 0.01,
                    -0.2 - (i / 40) as f32 * 0.12,
                    0.1,
                )
            })
            .collect();
        assert_eq!(infer_kind(&skirt, &body), GarmentKind::Skirt);
        let mut suit = top.clone();
        suit.extend(legs);
        assert_eq!(infer_kind(&suit, &body), GarmentKind::Jumpsuit);
    }
}
