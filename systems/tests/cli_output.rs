//! The command-line tool's output when its reader goes away.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

#[test]
fn a_closed_pipe_ends_a_listing_quietly() {
    // `deepcloth garments | head -1`: the reader takes one line and closes the pipe.
    let mut child = Command::new(env!("CARGO_BIN_EXE_deepcloth"))
        .arg("garments")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let mut first = String::new();
    BufReader::new(child.stdout.take().expect("piped"))
        .read_line(&mut first)
        .expect("one line");
    // The reader is dropped here: every later write finds the pipe closed. The listing (79 kB)
    // is longer than a pipe holds (64 kB), so the tool is still writing when that happens.
    let out = child.wait_with_output().expect("it ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(first.starts_with("{\"name\":"), "first line: {first}");
    assert!(
        out.status.success(),
        "exit {:?}, stderr: {stderr}",
        out.status
    );
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
}

/// `deepcloth ARGS...`'s stdout; the command must succeed.
fn run_ok(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_deepcloth"))
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The summary of a 2-character, 6-frame `crowd` run with `args` into `out`.
fn crowd_summary(args: &[&str], out: &std::path::Path) -> serde_json::Value {
    let mut all = vec!["crowd", "--characters", "2", "--frames", "6", "--out"];
    all.push(out.to_str().unwrap());
    all.extend_from_slice(args);
    run_ok(&all);
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// `deepcloth ARGS...`'s stdout as JSON lines.
fn json_lines(args: &[&str]) -> Vec<serde_json::Value> {
    run_ok(args)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect()
}

#[test]
fn garments_and_roundtrip_count_the_same_vertices() {
    // Both split the outfit after the push-out; the one-piece suit's cut moves with it.
    let listed = json_lines(&["garments", "--json"]);
    for outfit in ["male_casualsuit01", "male_casualsuit02"] {
        for r in json_lines(&["roundtrip", "--garment", outfit, "--json"]) {
            let name = r["garment"].as_str().unwrap();
            let l = listed
                .iter()
                .find(|l| l["name"] == name)
                .unwrap_or_else(|| panic!("{name} is not listed"));
            let vertices = r["single_layer_vertices"].as_u64().unwrap()
                + r["multi_layer_vertices"].as_u64().unwrap();
            assert_eq!(l["vertices"].as_u64(), Some(vertices), "{name}");
        }
    }
}

#[test]
fn an_exported_skirt_dresses_a_crowd_as_a_real_outfit() {
    let dir = std::env::temp_dir().join(format!("dc-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let dir_s = dir.to_str().unwrap();
    run_ok(&[
        "garments",
        "--export",
        "style/skirt_test_0001",
        "--to",
        dir_s,
    ]);
    let mhclo = dir.join("style_skirt_test_0001.mhclo");
    // Read back through the real-outfit path, it is a skirt again.
    let back = json_lines(&["roundtrip", "--garment", mhclo.to_str().unwrap(), "--json"]);
    assert_eq!(back.len(), 1);
    assert!(
        back[0]["garment"].as_str().unwrap().ends_with("/skirt"),
        "{:?}",
        back[0]
    );
    let summary = crowd_summary(&["--outfits", mhclo.to_str().unwrap()], &dir.join("crowd"));
    assert_eq!(summary["faults"], 0, "{summary}");
    for key in ["penetration_after", "layer_penetration_after"] {
        assert!(summary[key].as_f64().unwrap() < 0.01, "{key}: {summary}");
    }
    std::fs::remove_dir_all(dir).ok();
}

/// A crowd plays clips given by path, of a rig with joint names of its own (01_01's first 200
/// frames with Mixamo's), and refuses one that is not there, naming it.
#[test]
fn a_crowd_plays_a_clip_of_another_rig_given_by_path() {
    let dir = std::env::temp_dir().join(format!("dc-crowd-clip-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(deepcloth::assets::pose_clip_path("01_01")).unwrap();
    let (hierarchy, motion) = text.split_at(text.find("MOTION").unwrap());
    let hierarchy = hierarchy
        .replace("ROOT ", "ROOT mixamorig:")
        .replace("JOINT ", "JOINT mixamorig:");
    let mut rows = motion
        .lines()
        .skip(3)
        .take(200)
        .collect::<Vec<_>>()
        .join("\n");
    rows.push('\n');
    let clip = dir.join("mixamo_walk.bvh");
    std::fs::write(
        &clip,
        format!("{hierarchy}MOTION\nFrames: 200\nFrame Time: 0.008333\n{rows}"),
    )
    .unwrap();
    let clip_s = clip.to_str().unwrap();
    let summary = crowd_summary(&["--clips", clip_s], &dir.join("crowd"));
    assert_eq!(summary["faults"], 0, "{summary}");
    for c in summary["plan"]["characters"].as_array().unwrap() {
        assert_eq!(c["clip"], clip_s, "{c}");
    }
    assert!(
        summary["penetration_after"].as_f64().unwrap() < 0.01,
        "{summary}"
    );
    let missing = dir.join("missing.bvh");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_deepcloth"))
        .args(["crowd", "--clips", missing.to_str().unwrap(), "--out"])
        .arg(dir.join("crowd2"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("missing.bvh"), "{err}");
    std::fs::remove_dir_all(dir).ok();
}

/// `style edit --sigma -1,0` (the list may start with a minus) edits the garment's own latent:
/// its 0-sigma step is the garment as ParamNet decodes it, the first step of an interpolation
/// from it, not its truncation to the kept style components.
#[test]
fn a_style_edit_of_zero_sigmas_is_the_garment_itself() {
    let dir = std::env::temp_dir().join(format!("dc-style-edit-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (edit, interp) = (dir.join("edit"), dir.join("interp"));
    let garment = "style/upper_test_0001";
    let models = deepcloth::assets::assets_dir().join("models");
    let models = models.to_str().unwrap();
    run_ok(&[
        "style",
        "edit",
        "--garment",
        garment,
        "--component",
        "1",
        "--sigma",
        "-1,0",
        "--png",
        dir.join("edit.png").to_str().unwrap(),
        "--obj-dir",
        edit.to_str().unwrap(),
        "--models",
        models,
    ]);
    run_ok(&[
        "style",
        "interpolate",
        "--from",
        garment,
        "--to",
        "style/upper_test_0002",
        "--steps",
        "2",
        "--png",
        dir.join("interp.png").to_str().unwrap(),
        "--obj-dir",
        interp.to_str().unwrap(),
        "--models",
        models,
    ]);
    // The mesh: vertex positions and faces.
    let mesh = |p: std::path::PathBuf| -> (Vec<f64>, Vec<String>) {
        let text = std::fs::read_to_string(&p).expect("an OBJ step");
        let v = text
            .lines()
            .filter_map(|l| l.strip_prefix("v "))
            .flat_map(|l| l.split_whitespace().map(|x| x.parse::<f64>().unwrap()))
            .collect();
        let f = text
            .lines()
            .filter(|l| l.starts_with("f "))
            .map(String::from)
            .collect();
        (v, f)
    };
    // The same up to float rounding, which differs with the batch (one garment here, two in
    // the interpolation) and which the latent fit's 100 Adam steps carry along (14 µm at
    // most when measured): 0.1 mm.
    let same = |a: &(Vec<f64>, Vec<String>), b: &(Vec<f64>, Vec<String>)| {
        a.1 == b.1
            && a.0.len() == b.0.len()
            && a.0.iter().zip(&b.0).all(|(x, y)| (x - y).abs() < 1e-4)
    };
    let own = mesh(interp.join("interpolate_00.obj"));
    assert!(own.1.len() > 100);
    assert!(
        same(&mesh(edit.join("edit_01.obj")), &own),
        "0 sigmas is the garment"
    );
    assert!(
        !same(&mesh(edit.join("edit_00.obj")), &own),
        "-1 sigma is another garment"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn an_encoding_by_optimisation_lowers_the_loss_and_zero_steps_is_the_encoder() {
    let models = deepcloth::assets::assets_dir().join("models");
    let encode = |steps: &str| -> serde_json::Value {
        let out = run_ok(&[
            "style",
            "encode",
            "--garment",
            "style/upper_test_0001",
            "--fit-steps",
            steps,
            "--models",
            models.to_str().unwrap(),
        ]);
        serde_json::from_str(out.trim()).expect("one JSON line")
    };
    let (plain, fitted) = (encode("0"), encode("20"));
    let loss = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    assert_eq!(loss(&plain, "loss_encoded"), loss(&plain, "loss_fitted"));
    assert_eq!(loss(&plain, "loss_encoded"), loss(&fitted, "loss_encoded"));
    assert!(
        loss(&fitted, "loss_fitted") < 0.98 * loss(&fitted, "loss_encoded"),
        "{fitted}"
    );
    assert_ne!(plain["style"], fitted["style"]);
}

#[test]
fn garments_lists_a_style_space_with_its_held_out_side() {
    let lines = json_lines(&["garments", "--styles", "skirt", "--count", "5"]);
    assert_eq!(lines.len(), 10);
    for l in &lines {
        let (length, flare) = (
            l["spec"]["length"].as_f64().unwrap(),
            l["spec"]["flare"].as_f64().unwrap(),
        );
        let held_out = (0.55..0.65).contains(&length) || flare > 0.88;
        assert_eq!(l["split"] == "test", held_out, "{l}");
        let name = l["name"].as_str().unwrap();
        assert!(name.starts_with(&format!("style/skirt_{}_", l["split"].as_str().unwrap())));
    }
}
