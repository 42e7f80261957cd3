//! The body importer on a tiny synthetic hm08-like source: meshes, helpers, rig, weights,
//! targets; and its errors on malformed input.

use deepcloth::Error;
use deepcloth::body::{BodyBundle, BodyModel, MacroParams, MeshId};
use deepcloth::body::{MPFB_PREFIX, import_body, write_body_assets};
use deepcloth::error::Place;
use deepcloth::io::DirSource;
use std::io::Write;
use std::path::{Path, PathBuf};

const OBJ: &str = "\
v 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\n\
v 0 0 1\nv 10 0 1\nv 10 10 1\nv 0 10 1\n\
v 0 0 2\nv 10 0 2\nv 10 10 2\nv 0 10 2\n\
v 0 0 -1\nv 1 0 -1\nv 1 1 -1\nv 0 1 -1\n\
vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
g body\nf 1/1 2/2 3/3 4/4\n\
g helper-tights\nf 5/1 6/2 7/3 8/4\n\
g helper-skirt\nf 9/1 10/2 11/3 12/4\n\
g joint-a\nf 13/1 14/2 15/3 16/4\n";

fn rig(parent_of_b: &str) -> String {
    format!(
        r#"{{
 "A": {{"parent": "", "roll": 0.0, "head": {{"strategy": "CUBE", "cube_name": "joint-a"}}, "tail": {{"strategy": "MEAN", "vertex_indices": [2, 3]}}}},
 "B": {{"parent": "{parent_of_b}", "roll": 0.5, "head": {{"strategy": "MEAN", "vertex_indices": [2, 3]}}, "tail": {{"strategy": "VERTEX", "vertex_index": 4}}}}
}}"#
    )
}

const WEIGHTS: &str = r#"{"weights": {"A": [[0, 1.0], [1, 1.0], [4, 0.5], [5, 1.0], [6, 1.0], [7, 1.0], [8, 1.0], [9, 1.0], [10, 1.0], [11, 1.0]], "B": [[2, 1.0], [3, 1.0], [4, 0.5]]}}"#;

const MACRO: &str = r#"{"macrotargets": {"gender": {"parts": [{"lowest": -0.01, "highest": 1.01, "low": "female", "high": "male"}]}}}"#;

fn gz(text: &str) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(text.as_bytes()).unwrap();
    e.finish().unwrap()
}

fn make_source(tag: &str, rig_json: &str, weights: &str) -> PathBuf {
    let root = std::env::temp_dir().join(format!("dc-import-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let put = |rel: &str, bytes: &[u8]| {
        let p = root.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    };
    put(&format!("{MPFB_PREFIX}3dobjs/base.obj"), OBJ.as_bytes());
    put(
        &format!("{MPFB_PREFIX}rigs/standard/rig.cmu_mb.json"),
        rig_json.as_bytes(),
    );
    put(
        &format!("{MPFB_PREFIX}rigs/standard/weights.cmu_mb.json"),
        weights.as_bytes(),
    );
    put(
        &format!("{MPFB_PREFIX}targets/macrodetails/macro.json"),
        MACRO.as_bytes(),
    );
    // "male" moves vertex 2 by +1 dm in y and the joint cube by +0.4 dm in x.
    put(
        &format!("{MPFB_PREFIX}targets/macrodetails/male.target.gz"),
        &gz("# a comment\n2 0 1.0 0\n12 0.4 0 0\n13 0.4 0 0\n14 0.4 0 0\n15 0.4 0 0\n"),
    );
    put(&format!("{MPFB_PREFIX}LICENSE.md"), b"CC0");
    put("anny-0.0.0.dist-info/licenses/LICENSE", b"Apache-2.0");
    root
}

#[test]
fn imports_a_tiny_source_end_to_end() {
    let root = make_source("ok", &rig("A"), WEIGHTS);
    let mut src = DirSource::new(&root);
    let (bundle, report) = import_body(&mut src).unwrap();
    assert_eq!(
        report.mesh_rows,
        vec![
            ("body".into(), 4),
            ("helper-tights".into(), 4),
            ("helper-skirt".into(), 4)
        ]
    );
    assert_eq!(report.anchors, 1);
    assert_eq!(bundle.rest.len(), 13);
    assert_eq!(bundle.mesh("body").unwrap().triangles.len(), 2);
    // Decimetres to metres.
    assert!((bundle.rest[2] - glam::Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6);
    // The anchor is the cube's mean.
    assert!((bundle.rest[12] - glam::Vec3::new(0.05, 0.05, -0.1)).length() < 1e-6);
    // Encode, write, read back.
    let out = root.join("out");
    let written = write_body_assets(&mut src, &bundle, &report, &out, "test").unwrap();
    assert!(written.iter().any(|p| p.ends_with("PROVENANCE.md")));
    assert!(
        written
            .iter()
            .any(|p| p.ends_with("LICENSE-anny-Apache-2.0.txt"))
    );
    let back = BodyBundle::read(&out.join("hm08.dcbody")).unwrap();
    assert_eq!(back, bundle);
    // Shape: gender=1 applies the male target fully, and joints are re-placed.
    let model = BodyModel::new(back).unwrap();
    let female = model
        .shape(&MacroParams {
            gender: 0.0,
            ..Default::default()
        })
        .unwrap();
    let male = model
        .shape(&MacroParams {
            gender: 1.0,
            ..Default::default()
        })
        .unwrap();
    let d = male.mesh_rest(MeshId::Body)[2] - female.mesh_rest(MeshId::Body)[2];
    assert!(
        (d - glam::Vec3::new(0.0, 0.1, 0.0)).length() < 1e-4,
        "{d:?}"
    );
    let jd = male.skeleton.heads[0] - female.skeleton.heads[0];
    assert!(
        (jd.x - 0.04).abs() < 1e-4,
        "joint follows the shape: {jd:?}"
    );
    // Bone B's head is the mean of vertices 2 and 3; its tail vertex 4 is on the tights.
    assert!((female.skeleton.heads[1] - glam::Vec3::new(0.5, 1.0, 0.0)).length() < 1e-5);
    std::fs::remove_dir_all(root).unwrap();
}

#[test]
fn a_rig_naming_a_missing_bone_is_an_error_naming_the_bone() {
    let root = make_source("rig", &rig("Nope"), WEIGHTS);
    match import_body(&mut DirSource::new(&root)) {
        Err(Error::Parse {
            path,
            place,
            message,
        }) => {
            assert!(path.ends_with("rig.cmu_mb.json"), "{path:?}");
            assert_eq!(place, Place::Entry("B".into()));
            assert!(message.contains("Nope"));
        }
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(root).unwrap();
}

#[test]
fn malformed_json_and_unknown_weight_bones_name_the_place() {
    let root = make_source(
        "json",
        &rig("A"),
        "{\"weights\": {\"A\": [[0, 1.0],\n oops]}}",
    );
    match import_body(&mut DirSource::new(&root)) {
        Err(Error::Parse { path, place, .. }) => {
            assert!(path.ends_with("weights.cmu_mb.json"));
            assert_eq!(place, Place::Line(2));
        }
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&root).unwrap();
    let root = make_source("wb", &rig("A"), r#"{"weights": {"Z": [[0, 1.0]]}}"#);
    match import_body(&mut DirSource::new(&root)) {
        Err(Error::Parse { place, .. }) => assert_eq!(place, Place::Entry("Z".into())),
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(root).unwrap();
}

#[test]
fn a_missing_wheel_is_an_io_error_naming_it() {
    let err = deepcloth::io::open_source(Path::new("/nonexistent/anny.whl"))
        .err()
        .unwrap();
    assert!(err.to_string().contains("/nonexistent/anny.whl"));
}
