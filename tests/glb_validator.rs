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
