//! Every kind of .glb the project writes passes the Khronos glTF validator (npm
//! `gltf-validator`, installed into `.ci/` by `.ci/run`; `npm ci --prefix .ci` does it by hand),
//! and reads back with the runtime's vertices: in three.js (under node, when installed) and with
//! the `gltf` crate (everywhere).

use deepcloth::body::{BodyModel, MacroParams, MeshId};
use deepcloth::garment::BodySurface;
use deepcloth::garment::round_trip;
use deepcloth::garment::{prepare_outfit, resolve_garment_spec};
use deepcloth::io::{GlbMesh, split_by_uv, write_glb};
use deepcloth::uv::MapResolution;
use std::path::{Path, PathBuf};
use std::process::Command;

fn write_samples(dir: &Path) -> Vec<PathBuf> {
    let m = BodyModel::load_default().unwrap();
    let body = m.shape(&MacroParams::default()).unwrap();
    let surface = BodySurface::new(&m, &body);
    let mesh = m.mesh(MeshId::Body);
    let (p, uv, tris, src) = split_by_uv(
        body.mesh_rest(MeshId::Body),
        &mesh.uvs,
        &mesh.triangles,
        &mesh.triangle_uvs,
    );
    let n: Vec<_> = src
        .iter()
        .map(|&i| body.body_rest_normals[i as usize])
        .collect();
    let body_glb = dir.join("body.glb");
    write_glb(
        &body_glb,
        &[GlbMesh {
            name: "body",
            positions: &p,
            normals: Some(&n),
            uvs: Some(&uv),
            triangles: &tris,
            colour: [0.8, 0.7, 0.6],
        }],
    )
    .unwrap();
    let (path, part) = resolve_garment_spec("male_worksuit01/jumpsuit").unwrap();
    let prep = prepare_outfit(&path, part.as_deref(), &m, &body, &surface)
        .unwrap()
        .remove(0);
    let (_, meshes) =
        round_trip(&prep, &m, &body, &surface, MapResolution::R64, None, dir).unwrap();
    let r = &meshes.regenerated;
    let garment_glb = dir.join("garment.glb");
    write_glb(
        &garment_glb,
        &[
            GlbMesh {
                name: "resampled",
                positions: &meshes.resampled,
                normals: None,
                uvs: None,
                triangles: &prep.garment.triangles,
                colour: [0.2, 0.4, 0.9],
            },
            GlbMesh {
                name: "regenerated",
                positions: &r.positions,
                normals: Some(&r.normals),
                uvs: None,
                triangles: &r.triangles,
                colour: [0.9, 0.5, 0.2],
            },
        ],
    )
    .unwrap();
    // The crowd's animated scene: skinned bodies, morphing garments, one animation.
    let crowd = dir.join("crowd");
    deepcloth_systems::cli::run(<deepcloth_systems::cli::Cli as clap::Parser>::parse_from([
        "deepcloth",
        "crowd",
        "--characters",
        "2",
        "--frames",
        "3",
        "--res",
        "64",
        "--out",
        crowd.to_str().unwrap(),
    ]))
    .unwrap();
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(crowd.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["frames"], 3);
    for stage in [
        "pose_update",
        "normal_map",
        "decode",
        "collision",
        "mesh_rebuild",
    ] {
        assert!(
            summary["stage_ms"][stage].as_f64().unwrap() > 0.0,
            "{stage}"
        );
    }
    assert!(crowd.join("contact_sheet.png").exists());
    vec![body_glb, garment_glb, crowd.join("scene.glb")]
}

#[test]
fn written_glb_files_pass_the_khronos_validator() {
    let dir = std::env::temp_dir().join(format!("dc-glb-{}", std::process::id()));
    let files = write_samples(&dir);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let root = root.as_path();
    let installed = root.join(".ci/node_modules/gltf-validator").exists();
    if !installed {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install the validator (`npm ci --prefix .ci`)"
        );
        eprintln!(
            "gltf-validator is not installed; run `npm ci --prefix .ci` to check the files with it"
        );
        return;
    }
    let out = Command::new("node")
        .arg(root.join(".ci/validate-glb.mjs"))
        .args(&files)
        .output()
        .expect("node runs");
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}");
    assert!(
        out.status.success(),
        "validator reported errors:\n{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(text.matches(": 0 errors").count(), files.len());
    std::fs::remove_dir_all(dir).ok();
}

/// Whether a node package is installed under `.ci/`; outside CI a missing one skips the test.
fn ci_package(name: &str) -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let root = root.as_path();
    if root.join(".ci/node_modules").join(name).exists() {
        return Some(root.to_path_buf());
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI must install {name} (`npm ci --prefix .ci`)"
    );
    eprintln!("{name} is not installed; run `npm ci --prefix .ci` to run this check");
    None
}

/// The crowd scene (one character, three frames at 64²) written by `deepcloth crowd` into
/// `dir`, and the same crowd stepped to its third frame in the runtime: (body vertices,
/// garment vertices of each garment), world frame.
fn crowd_scene_and_runtime(dir: &Path) -> (Vec<glam::Vec3>, Vec<Vec<glam::Vec3>>) {
    use deepcloth::uv::MapResolution;
    use deepcloth_systems::ActiveDeformer;
    use deepcloth_systems::crowd::{CrowdAssets, crowd_app, plan_crowd, spawn_crowd};
    deepcloth_systems::cli::run(<deepcloth_systems::cli::Cli as clap::Parser>::parse_from([
        "deepcloth",
        "crowd",
        "--characters",
        "1",
        "--frames",
        "3",
        "--res",
        "64",
        "--seed",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]))
    .unwrap();
    let model = BodyModel::load_default().unwrap();
    let plan = plan_crowd(1, 1).unwrap();
    let assets = CrowdAssets::load(&model, &plan, MapResolution::R64).unwrap();
    let config = deepcloth_systems::RuntimeConfig {
        map_resolution: MapResolution::R64,
        ..Default::default()
    };
    let mut app = crowd_app(&model, config, ActiveDeformer::skinned());
    let crowd = spawn_crowd(app.world_mut(), &plan, &assets).unwrap();
    for _ in 0..3 {
        app.update();
    }
    let (body, garments) = &crowd.characters[0];
    let w = app.world();
    let posed = w
        .get::<deepcloth_systems::PosedBodyState>(*body)
        .unwrap()
        .0
        .as_ref()
        .unwrap();
    let body_now = posed.mesh_positions(&model, MeshId::Body).to_vec();
    let garments_now = garments
        .iter()
        .map(|g| {
            w.get::<deepcloth_systems::GarmentMesh>(*g)
                .unwrap()
                .positions
                .clone()
        })
        .collect();
    (body_now, garments_now)
}

/// Distances between two vertex lists, sorted.
fn sorted_distances(a: &[glam::Vec3], b: &[glam::Vec3]) -> Vec<f32> {
    assert_eq!(a.len(), b.len(), "every vertex");
    let mut d: Vec<f32> = a.iter().zip(b).map(|(p, q)| p.distance(*q)).collect();
    d.sort_by(f32::total_cmp);
    d
}

/// Bodies are skinned by a viewer from the joint animation with their four strongest weights,
/// renormalised (7 % of hm08's vertices have more, losing up to 12 % of their weight); the
/// runtime blends all of them. Garments are stored vertex for vertex.
fn assert_plays_back(who: &str, body: &[f32], garments: &[Vec<f32>]) {
    let mean = body.iter().sum::<f32>() / body.len() as f32;
    let (p99, max) = (body[body.len() * 99 / 100], body[body.len() - 1]);
    let g = garments
        .iter()
        .map(|d| d[d.len() - 1])
        .fold(0.0f32, f32::max);
    eprintln!("{who} vs runtime: garment max {g} m; body mean {mean} m, p99 {p99} m, max {max} m");
    assert!(g < 1e-4, "{who}: garment vertices off by {g} m");
    assert!(
        mean < 5e-4 && p99 < 5e-3 && max < 0.02,
        "{who}: body vertices off"
    );
}

#[test]
fn three_js_plays_the_crowd_scene_with_the_runtimes_vertices() {
    let Some(root) = ci_package("three") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("dc-three-{}", std::process::id()));
    let (body_now, garments_now) = crowd_scene_and_runtime(&dir);
    let n = body_now.len().max(garments_now[0].len());
    let out = Command::new("node")
        .arg(root.join(".ci/load-three.mjs"))
        .arg(dir.join("scene.glb"))
        .arg(format!("{}", 2.0 / 30.0))
        .arg(n.to_string())
        .output()
        .expect("node runs");
    assert!(
        out.status.success(),
        "three.js: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["skinned"], 1);
    // Three frames at 30 fps: the animation lasts two frame times.
    let duration = v["duration"].as_f64().unwrap();
    assert!((duration - 2.0 / 30.0).abs() < 1e-4, "duration {duration}");
    assert_eq!(v["morphed"].as_u64().unwrap() as usize, garments_now.len());
    let theirs = |key: &str| -> Vec<glam::Vec3> {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let p: Vec<f32> = p
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap() as f32)
                    .collect();
                glam::Vec3::new(p[0], p[1], p[2])
            })
            .collect()
    };
    // load-three.mjs reports the first garment.
    let g = sorted_distances(&theirs("garment"), &garments_now[0]);
    let b = sorted_distances(&theirs("body"), &body_now);
    assert_plays_back("three.js", &b, &[g]);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn the_gltf_crate_plays_the_crowd_scene_with_the_runtimes_vertices() {
    // The same check as three.js's, in Rust, so that it runs wherever the tests do: the
    // scene is read with the `gltf` crate and evaluated at its last keyframe by the glTF
    // rules (node hierarchy, joint matrices times inverse bind matrices, morph weights).
    let dir = std::env::temp_dir().join(format!("dc-gltf-{}", std::process::id()));
    let (body_now, garments_now) = crowd_scene_and_runtime(&dir);
    let scene = read_back::Scene::read(&dir.join("scene.glb"), 2);
    assert_eq!(scene.skinned.len(), 1, "one skinned body");
    assert_eq!(scene.morphed.len(), garments_now.len(), "every garment");
    let b = sorted_distances(&scene.skinned[0], &body_now);
    let g: Vec<Vec<f32>> = scene
        .morphed
        .iter()
        .zip(&garments_now)
        .map(|(a, b)| sorted_distances(a, b))
        .collect();
    assert_plays_back("gltf crate", &b, &g);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn static_glb_meshes_read_back_exactly() {
    let m = BodyModel::load_default().unwrap();
    let body = m.shape(&MacroParams::default()).unwrap();
    let mesh = m.mesh(MeshId::Body);
    let (p, uv, tris, _) = split_by_uv(
        body.mesh_rest(MeshId::Body),
        &mesh.uvs,
        &mesh.triangles,
        &mesh.triangle_uvs,
    );
    let dir = std::env::temp_dir().join(format!("dc-glb-static-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("body.glb");
    write_glb(
        &path,
        &[GlbMesh {
            name: "body",
            positions: &p,
            normals: None,
            uvs: Some(&uv),
            triangles: &tris,
            colour: [0.8, 0.7, 0.6],
        }],
    )
    .unwrap();
    let meshes = read_back::static_meshes(&path);
    assert_eq!(meshes.len(), 1);
    let read = &meshes[0];
    assert_eq!(read.name, "body");
    assert_eq!(read.positions, p, "positions stored exactly");
    assert_eq!(read.triangles, tris, "triangles stored exactly");
    // glTF's UV origin is the top left: v is flipped on the way out.
    let flipped: Vec<glam::Vec2> = uv.iter().map(|t| glam::Vec2::new(t.x, 1.0 - t.y)).collect();
    assert_eq!(read.uvs.len(), uv.len(), "a UV a vertex");
    let worst = read
        .uvs
        .iter()
        .zip(&flipped)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-6, "UVs off by {worst}");
    std::fs::remove_dir_all(dir).ok();
}

/// Reading .glb files back with the `gltf` crate.
mod read_back {
    use glam::{Mat4, Quat, Vec2, Vec3};
    use gltf::animation::util::ReadOutputs;
    use std::path::Path;

    fn open(path: &Path) -> (gltf::Document, Vec<u8>) {
        let bytes = std::fs::read(path).unwrap();
        let g = gltf::Gltf::from_slice(&bytes).unwrap();
        let blob = g.blob.clone().expect("a .glb holds its binary chunk");
        (g.document, blob)
    }

    /// One mesh as stored.
    pub struct StaticMesh {
        pub name: String,
        pub positions: Vec<Vec3>,
        pub uvs: Vec<Vec2>,
        pub triangles: Vec<[u32; 3]>,
    }

    /// Every mesh of the file's first primitive each.
    pub fn static_meshes(path: &Path) -> Vec<StaticMesh> {
        let (doc, blob) = open(path);
        doc.meshes()
            .map(|mesh| {
                let prim = mesh.primitives().next().expect("a primitive");
                let r = prim.reader(|_| Some(&blob[..]));
                let positions = r.read_positions().unwrap().map(Vec3::from).collect();
                let uvs = r
                    .read_tex_coords(0)
                    .map(|t| t.into_f32().map(Vec2::from).collect())
                    .unwrap_or_default();
                let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
                let triangles = idx.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
                StaticMesh {
                    name: mesh.name().unwrap_or("").to_string(),
                    positions,
                    uvs,
                    triangles,
                }
            })
            .collect()
    }

    /// A scene's meshes evaluated at one keyframe: skinned meshes and morphed meshes.
    pub struct Scene {
        pub skinned: Vec<Vec<Vec3>>,
        pub morphed: Vec<Vec<Vec3>>,
    }

    impl Scene {
        /// Reads `path` and evaluates it at keyframe `key` of its one animation.
        pub fn read(path: &Path, key: usize) -> Scene {
            let (doc, blob) = open(path);
            let n = doc.nodes().count();
            let mut local: Vec<(Vec3, Quat, Vec3)> = doc
                .nodes()
                .map(|node| {
                    let (t, r, s) = node.transform().decomposed();
                    (Vec3::from(t), Quat::from_array(r), Vec3::from(s))
                })
                .collect();
            let mut weights: Vec<Option<Vec<f32>>> = vec![None; n];
            let anim = doc.animations().next().expect("one animation");
            for ch in anim.channels() {
                let node = ch.target().node().index();
                let r = ch.reader(|_| Some(&blob[..]));
                let times: Vec<f32> = r.read_inputs().unwrap().collect();
                assert!(key < times.len(), "keyframe {key} of {}", times.len());
                match r.read_outputs().unwrap() {
                    ReadOutputs::Translations(t) => {
                        local[node].0 = t.map(Vec3::from).nth(key).unwrap()
                    }
                    ReadOutputs::Rotations(q) => {
                        local[node].1 = q.into_f32().map(Quat::from_array).nth(key).unwrap()
                    }
                    ReadOutputs::Scales(s) => local[node].2 = s.map(Vec3::from).nth(key).unwrap(),
                    ReadOutputs::MorphTargetWeights(w) => {
                        let all: Vec<f32> = w.into_f32().collect();
                        let per = all.len() / times.len();
                        weights[node] = Some(all[key * per..(key + 1) * per].to_vec());
                    }
                }
            }
            // World matrices, parents before children (from the scene's roots down).
            let mut world = vec![Mat4::IDENTITY; n];
            let scene = doc.default_scene().expect("a default scene");
            let mut stack: Vec<(gltf::Node, Mat4)> =
                scene.nodes().map(|r| (r, Mat4::IDENTITY)).collect();
            while let Some((node, parent)) = stack.pop() {
                let (t, r, s) = local[node.index()];
                let m = parent * Mat4::from_scale_rotation_translation(s, r, t);
                world[node.index()] = m;
                stack.extend(node.children().map(|c| (c, m)));
            }
            let (mut skinned, mut morphed) = (Vec::new(), Vec::new());
            for node in doc.nodes() {
                let Some(mesh) = node.mesh() else { continue };
                let prim = mesh.primitives().next().expect("a primitive");
                let r = prim.reader(|_| Some(&blob[..]));
                let base: Vec<Vec3> = r.read_positions().unwrap().map(Vec3::from).collect();
                if let Some(skin) = node.skin() {
                    let ibm: Vec<Mat4> = skin
                        .reader(|_| Some(&blob[..]))
                        .read_inverse_bind_matrices()
                        .unwrap()
                        .map(|m| Mat4::from_cols_array_2d(&m))
                        .collect();
                    let joints: Vec<Mat4> = skin
                        .joints()
                        .zip(&ibm)
                        .map(|(j, b)| world[j.index()] * *b)
                        .collect();
                    let js: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
                    let ws: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
                    skinned.push(
                        base.iter()
                            .zip(js.iter().zip(&ws))
                            .map(|(p, (j, w))| {
                                (0..4)
                                    .map(|k| joints[j[k] as usize].transform_point3(*p) * w[k])
                                    .sum()
                            })
                            .collect(),
                    );
                } else {
                    let w = weights[node.index()]
                        .clone()
                        .or_else(|| mesh.weights().map(<[f32]>::to_vec))
                        .unwrap_or_default();
                    let mut p = base;
                    for ((dp, _, _), wk) in r.read_morph_targets().zip(&w) {
                        for (x, d) in p.iter_mut().zip(dp.expect("position targets")) {
                            *x += Vec3::from(d) * *wk;
                        }
                    }
                    morphed.push(
                        p.iter()
                            .map(|x| world[node.index()].transform_point3(*x))
                            .collect(),
                    );
                }
            }
            Scene { skinned, morphed }
        }
    }
}
