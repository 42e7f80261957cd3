//! InferNet end to end through the command line: `train infernet` on synthetic scans of a
//! tiny sampled dataset, `eval infernet` beside the direct projection and ParamNet's own, warm
//! starts, and `infer` on OBJ and GLB scans (kind inferred, style edited, animated, bad scans
//! refused); and the shipped InferNets on scans of unseen styles.

mod common;

use common::{BIN, fresh_dir, run, tiny_dataset};
use std::path::Path;
use std::process::Command;

/// Writes garment `name` skinned onto frame `frame` of 01_01 (default body) as an OBJ scan, and
/// the same as a GLB beside it.
fn write_scan(path: &Path, name: &str, frame: usize) {
    use std::fmt::Write;
    let model = deepcloth::body::BodyModel::load_default().unwrap();
    let body = model.shape(&Default::default()).unwrap();
    let surface = deepcloth::garment::BodySurface::new(&model, &body);
    let prep = deepcloth::garment::prepare(name, &model, &body, &surface)
        .unwrap()
        .remove(0);
    let bvh = deepcloth::motion::Bvh::read(&deepcloth::assets::pose_clip_path("01_01")).unwrap();
    let rt = deepcloth::motion::Retargeter::for_clip(&bvh, &body.skeleton).unwrap();
    let posed = body
        .pose(
            &rt.pose(&bvh, frame).unwrap(),
            deepcloth::body::SkinningMethod::Linear,
        )
        .unwrap();
    let verts = prep.skinned(&body, &posed.skeleton);
    let mut text = String::new();
    for v in &verts {
        writeln!(text, "v {} {} {}", v.x, v.y, v.z).unwrap();
    }
    for t in &prep.garment.triangles {
        writeln!(text, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
    std::fs::write(path, text).unwrap();
    deepcloth::io::write_glb(
        &path.with_extension("glb"),
        &[deepcloth::io::GlbMesh {
            name: "scan",
            positions: &verts,
            normals: None,
            uvs: None,
            triangles: &prep.garment.triangles,
            colour: [0.5; 3],
        }],
    )
    .unwrap();
}

#[test]
fn a_tiny_infernet_trains_evaluates_and_infers_from_obj_and_glb_scans() {
    let root = fresh_dir("dc-infernet-cli");
    let data = root.join("data");
    let d = data.to_str().unwrap();
    tiny_dataset(&data, "10", "3");
    // InferNet on scans of the same frames, against the shipped lower ParamNet's latents: a
    // few steps run, and its evaluation reports each occlusion beside ParamNet's own.
    let infer = root.join("infernet");
    let paramnet_lower = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/models/paramnet_lower")
        .to_str()
        .unwrap()
        .to_string();
    // The arguments of a tiny InferNet run into `out` against the shipped lower ParamNet.
    let train_infernet = |out: &Path, steps: &str, extra: &[&str]| -> Vec<String> {
        [
            "train",
            "infernet",
            "--data",
            d,
            "--kind",
            "lower",
            "--style-model",
            paramnet_lower.as_str(),
            "--steps",
            steps,
            "--batch",
            "2",
            "--points",
            "256",
            "--val-samples",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]
        .iter()
        .chain(extra)
        .map(|s| s.to_string())
        .collect()
    };
    fn strs(args: &[String]) -> Vec<&str> {
        args.iter().map(String::as_str).collect()
    }
    run(&strs(&train_infernet(&infer, "3", &[])));
    // `eval infernet` of a tiny run on one frame of one sequence, a JSON value a line.
    let eval_tiny = |model: &Path| -> Vec<serde_json::Value> {
        run(&[
            "eval",
            "infernet",
            "--data",
            d,
            "--split",
            "all",
            "--model",
            model.to_str().unwrap(),
            "--frames",
            "1",
            "--max-sequences",
            "1",
        ])
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
    };
    let lines = eval_tiny(&infer);
    // Each of the three occlusions for InferNet and for the direct projection, and the four
    // references (ParamNet's own fitted: trousers are a body-UV kind).
    let sources: Vec<&serde_json::Value> = lines.iter().map(|l| &l["source"]).collect();
    assert_eq!(lines.len(), 10, "{sources:?}");
    assert!(lines.iter().any(|l| l["source"] == "paramnet_own_fitted"));
    assert!(
        lines
            .iter()
            .any(|l| l["source"] == "paramnet_own_pca_truncated")
    );
    assert!(lines.iter().any(|l| l["source"] == "paramnet_own"));
    assert!(lines.iter().any(|l| l["source"] == "mean_latent"));
    for source in ["infernet", "direct_projection"] {
        let n = lines.iter().filter(|l| l["source"] == source).count();
        assert_eq!(n, 3, "{source}: {lines:?}");
    }
    for l in &lines {
        assert!(l["chamfer_mm"].as_f64().is_some_and(f64::is_finite), "{l}");
    }
    // `infer`: a scan (the lower style skinned onto 01_01's frame 10, as an OBJ) gives a kind,
    // style parameters and a rebuilt rest garment; an edit moves the style; a scan of nothing
    // is refused naming the file.
    let scan = root.join("scan.obj");
    write_scan(&scan, "style/lower_train_0000", 10);
    let infer_model_with = |model: &Path, extra: &[&str]| -> serde_json::Value {
        let out = root.join("inferred.obj");
        let mut args = vec![
            "infer",
            "--scan",
            scan.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        let line: serde_json::Value = serde_json::from_str(run(&args).trim()).unwrap();
        assert!(out.exists());
        line
    };
    let infer_args_with = |extra: &[&str]| infer_model_with(&infer, extra);
    let infer_args = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["--bvh", "01_01", "--frame", "10"];
        args.extend_from_slice(extra);
        infer_args_with(&args)
    };
    let plain = infer_args(&[]);
    assert_eq!(
        plain["kind"], "lower",
        "the kind is inferred from the scan: {plain}"
    );
    assert!(plain["vertices"].as_u64().unwrap() > 100, "{plain}");
    let edited = infer_args(&["--kind", "lower", "--edit", "component=0,sigma=2"]);
    let (a, b) = (
        plain["style"][0].as_f64().unwrap(),
        edited["style"][0].as_f64().unwrap(),
    );
    assert!((b - a - 2.0).abs() < 1e-3, "{a} -> {b}");
    // A warm start from the run: one step at a vanishing rate gives its style back, and a
    // warm start of another network is refused naming the source run.
    let warm = root.join("infernet_warm");
    let source = root.join("infernet_source");
    std::fs::create_dir_all(&source).unwrap();
    for f in ["run.json", "model.bpk"] {
        std::fs::copy(infer.join(f), source.join(f)).unwrap();
    }
    let warm_args = |out: &Path, extra: &[&str]| -> Vec<String> {
        let mut e = vec!["--lr", "1e-9", "--init-from", source.to_str().unwrap()];
        e.extend_from_slice(extra);
        train_infernet(out, "1", &e)
    };
    run(&strs(&warm_args(&warm, &[])));
    let warmed = infer_model_with(&warm, &["--bvh", "01_01", "--frame", "10"]);
    let gap: f64 = (0..plain["style"].as_array().unwrap().len())
        .map(|k| (warmed["style"][k].as_f64().unwrap() - plain["style"][k].as_f64().unwrap()).abs())
        .fold(0.0, f64::max);
    assert!(gap < 1e-3, "the warm start moved the style by {gap}");
    for other in [["--features", "position"], ["--target-body", "default"]] {
        let refused = Command::new(BIN)
            .args(warm_args(&root.join("never_warm"), &other))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert!(
            !refused.status.success()
                && stderr.contains("another network")
                && stderr.contains("infernet_source"),
            "{other:?}: {stderr}"
        );
    }
    // Targets of the style made for the default body: kept in `run.json` (a run of worn
    // targets leaves the field out) and what the evaluation measures against.
    let on_default = root.join("infernet_default");
    run(&strs(&train_infernet(
        &on_default,
        "1",
        &["--target-body", "default"],
    )));
    let run_json = |dir: &Path| std::fs::read_to_string(dir.join("run.json")).unwrap();
    assert!(run_json(&on_default).contains("\"target_body\": \"default\""));
    assert!(!run_json(&infer).contains("target_body"));
    let against = eval_tiny(&on_default);
    assert!(
        against.len() == 10 && against.iter().all(|l| l["reference"] == "default_body"),
        "{} lines",
        against.len()
    );
    // A resume reads its checkpoint, not the warm start's source, which may be gone.
    std::fs::remove_dir_all(&source).unwrap();
    run(&strs(&warm_args(&warm, &["--resume"])));
    // `--animate`: the rebuilt garment runs through the runtime with the shipped AnimNet.
    let anim_glb = root.join("inferred.glb");
    let shipped_anim = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/animnet");
    let animated = infer_args(&[
        "--animate",
        "01_03",
        "--frames",
        "3",
        "--anim-model",
        shipped_anim.to_str().unwrap(),
        "--out-glb",
        anim_glb.to_str().unwrap(),
    ]);
    let anim = &animated["animation"];
    assert_eq!(anim["frames"], 3, "{animated}");
    assert_eq!(anim["deform"], "neural", "{animated}");
    assert_eq!(anim["faults"], 0, "{animated}");
    assert_eq!(&std::fs::read(&anim_glb).unwrap()[..4], b"glTF");
    // The same scan as a GLB reads to the same points, so to the same style.
    let glb = scan.with_extension("glb");
    let out = root.join("from_glb.obj");
    let from_glb: serde_json::Value = serde_json::from_str(
        run(&[
            "infer",
            "--scan",
            glb.to_str().unwrap(),
            "--bvh",
            "01_01",
            "--frame",
            "10",
            "--model",
            infer.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--json",
        ])
        .trim(),
    )
    .unwrap();
    assert_eq!(from_glb["style"], plain["style"], "{from_glb}");
    // The body as a posed mesh (`deepcloth body` on the same frame) stands in for the clip.
    let body_obj = root.join("body.obj");
    run(&[
        "body",
        "--bvh",
        "01_01",
        "--frame",
        "10",
        "--out",
        body_obj.to_str().unwrap(),
    ]);
    let from_mesh = infer_args_with(&["--body", body_obj.to_str().unwrap()]);
    assert_eq!(from_mesh["kind"], "lower", "{from_mesh}");
    let gap: f64 = (0..from_mesh["style"].as_array().unwrap().len())
        .map(|k| {
            (from_mesh["style"][k].as_f64().unwrap() - plain["style"][k].as_f64().unwrap()).abs()
        })
        .fold(0.0, f64::max);
    assert!(
        gap < 0.05,
        "the fitted root frame gives the clip's style: {gap}"
    );
    let empty = root.join("empty.obj");
    std::fs::write(&empty, "# nothing\n").unwrap();
    let out = Command::new(BIN)
        .args(["infer", "--scan", empty.to_str().unwrap(), "--bvh", "01_01"])
        .args(["--model", infer.to_str().unwrap(), "--out"])
        .arg(root.join("never.obj"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("empty.obj") && err.contains("no points"),
        "{err}"
    );
    std::fs::remove_dir_all(root).ok();
}

#[test]
fn the_shipped_infernets_give_unseen_styles_back_from_their_scans() {
    shipped_infernet_gives_back("style/lower_test_0001", "lower");
    // A skirt the skirt model reads well: over all its test scans it is at 14 mm (MODELS.md),
    // so this guards the shipped model and the cylinder's path through `infer`, not the figure.
    shipped_infernet_gives_back("style/skirt_test_0006", "skirt");
}

/// A held-out test style of `kind` simulated on the first frames of 01_01: its scans, at each
/// occlusion, give the garment back within the 8 mm chamfer (with a margin for one
/// garment), and better than projecting the scan onto the body (or the skirt cylinder) does;
/// `infer` finds the shipped model by the scan's kind and animates the garment with the
/// shipped AnimNet for it.
fn shipped_infernet_gives_back(style: &str, kind: &str) {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let root = fresh_dir(&format!("dc-shipped-infer-{kind}"));
    let in_repo = |args: &[&str]| -> String {
        let out = Command::new(BIN)
            .current_dir(&repo)
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "deepcloth {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let data = root.join("data");
    in_repo(&[
        "dataset",
        "--out",
        data.to_str().unwrap(),
        "--garments",
        style,
        "--clips",
        "01_01",
        "--frames",
        "4",
        "--seed",
        "9",
    ]);
    let model = format!("assets/models/infernet_{kind}");
    let lines: Vec<serde_json::Value> = in_repo(&[
        "eval",
        "infernet",
        "--data",
        data.to_str().unwrap(),
        "--split",
        "all",
        "--model",
        &model,
        "--frames",
        "2",
    ])
    .lines()
    .map(|l| serde_json::from_str(l).unwrap())
    .collect();
    let chamfer = |source: &str, occ: f64| -> Option<f64> {
        lines
            .iter()
            .find(|l| l["source"] == source && l["occlusion"].as_f64() == Some(occ))
            .and_then(|l| l["chamfer_mm"].as_f64())
    };
    for occ in [0.0, 0.15, 0.3] {
        let inferred = chamfer("infernet", occ)
            .unwrap_or_else(|| panic!("no InferNet line at {occ}: {lines:?}"));
        let direct = chamfer("direct_projection", occ);
        assert!(
            inferred < 10.0 && direct.is_none_or(|d| inferred < d),
            "{style} at {occ}: InferNet {inferred:.1} mm, direct projection {direct:?} mm"
        );
    }
    let scan = root.join("scan.obj");
    write_scan(&scan, style, 30);
    let out = root.join("inferred.obj");
    let glb = root.join("inferred.glb");
    let line: serde_json::Value = serde_json::from_str(
        in_repo(&[
            "infer",
            "--scan",
            scan.to_str().unwrap(),
            "--bvh",
            "01_01",
            "--frame",
            "30",
            "--json",
            "--out",
            out.to_str().unwrap(),
            "--animate",
            "01_03",
            "--frames",
            "2",
            "--out-glb",
            glb.to_str().unwrap(),
        ])
        .trim(),
    )
    .unwrap();
    assert_eq!(line["kind"], kind, "{line}");
    assert_eq!(line["points_read"], 2048, "{line}");
    assert!(out.exists());
    // The default models are every shipped AnimNet, the skirt's among them.
    let anim = &line["animation"];
    assert_eq!(anim["deform"], "neural", "{line}");
    assert_eq!(anim["faults"], 0, "{line}");
    let models = anim["anim_model"].to_string();
    assert!(
        models.contains("animnet_skirt") && models.contains("assets/models/animnet\""),
        "{line}"
    );
    assert_eq!(&std::fs::read(&glb).unwrap()[..4], b"glTF");
    let off_body = line["median_body_distance_m"].as_f64().unwrap();
    assert!(off_body < 0.1, "a worn {kind} sits on the body: {line}");
    // The same scan turned Z up lies beside the body, within 1.5 m of its root: refused, with
    // the reason.
    let turned = root.join("turned.obj");
    let text: String = std::fs::read_to_string(&scan)
        .unwrap()
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(xyz) => {
                let v: Vec<f32> = xyz.split_whitespace().map(|x| x.parse().unwrap()).collect();
                format!("v {} {} {}\n", v[0], -v[2], v[1])
            }
            None => format!("{l}\n"),
        })
        .collect();
    std::fs::write(&turned, text).unwrap();
    let refused = Command::new(BIN)
        .current_dir(&repo)
        .args([
            "infer",
            "--scan",
            turned.to_str().unwrap(),
            "--bvh",
            "01_01",
        ])
        .args(["--frame", "30", "--out"])
        .arg(root.join("never.obj"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && err.contains("turned.obj") && err.contains("surface"),
        "{err}"
    );
    std::fs::remove_dir_all(root).ok();
}
