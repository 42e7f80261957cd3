//! Every kind of .glb the project writes passes the Khronos glTF validator (npm
//! `gltf-validator`, installed into `.ci/` by `.ci/run`; `npm ci --prefix .ci` does it by hand).

use deepcloth::body::{BodyModel, MacroParams, MeshId};
use deepcloth::garment::BodySurface;
use deepcloth::garment::library::{prepare_outfit, resolve_garment_spec};
use deepcloth::garment::roundtrip::round_trip;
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
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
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
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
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

#[test]
fn three_js_plays_the_crowd_scene_with_the_runtimes_vertices() {
    use deepcloth::uv::MapResolution;
    use deepcloth_systems::crowd::{CrowdAssets, DeformKind, crowd_app, plan_crowd, spawn_crowd};
    let Some(root) = ci_package("three") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("dc-three-{}", std::process::id()));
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
    // The same crowd in the runtime, to its third frame.
    let model = BodyModel::load_default().unwrap();
    let plan = plan_crowd(1, 1).unwrap();
    let assets = CrowdAssets::load(&model, &plan, MapResolution::R64).unwrap();
    let config = deepcloth_systems::RuntimeConfig {
        map_resolution: MapResolution::R64,
        ..Default::default()
    };
    let mut app = crowd_app(&model, config, DeformKind::Skin);
    let crowd = spawn_crowd(app.world_mut(), &plan, &assets);
    for _ in 0..3 {
        app.update();
    }
    let (body, garments) = &crowd.characters[0];
    let w = app.world();
    let posed = &w.get::<deepcloth_systems::PosedBodyState>(*body).unwrap().0;
    let body_now = posed.mesh_positions(&model, MeshId::Body);
    let garment_now = &w
        .get::<deepcloth_systems::GarmentMesh>(garments[0])
        .unwrap()
        .positions;

    let n = body_now.len().max(garment_now.len());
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
    assert_eq!(v["morphed"].as_u64().unwrap() as usize, garments.len());
    // Distances from three.js's vertices to the runtime's, sorted.
    let diffs = |key: &str, ours: &[glam::Vec3]| {
        let theirs = v[key].as_array().unwrap();
        assert_eq!(theirs.len(), ours.len(), "{key}: every vertex");
        let mut d: Vec<f32> = theirs
            .iter()
            .zip(ours)
            .map(|(p, q)| {
                let p: Vec<f32> = p
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap() as f32)
                    .collect();
                glam::Vec3::new(p[0], p[1], p[2]).distance(*q)
            })
            .collect();
        d.sort_by(f32::total_cmp);
        d
    };
    // Garments are stored vertex for vertex. Bodies are skinned by three.js from the joint
    // animation with their four strongest weights, renormalised (7 % of hm08's vertices have
    // more, losing up to 12 % of their weight); the runtime blends all of them.
    let g = diffs("garment", garment_now);
    let b = diffs("body", body_now);
    let mean = b.iter().sum::<f32>() / b.len() as f32;
    let (p99, max) = (b[b.len() * 99 / 100], b[b.len() - 1]);
    eprintln!(
        "three.js vs runtime: garment max {} m; body mean {mean} m, p99 {p99} m, max {max} m",
        g[g.len() - 1]
    );
    assert!(g[g.len() - 1] < 1e-4, "garment vertices off");
    assert!(mean < 5e-4 && p99 < 5e-3 && max < 0.02, "body vertices off");
    std::fs::remove_dir_all(dir).ok();
}
