//! AnimNet end to end through the command line on a tiny sampled dataset: `dataset --sample`,
//! `train animnet`, `eval animnet`. An untrained residual network is exactly the skinning
//! baseline (its head starts at zero), and a few steps of training lower the loss.

use deepcloth_nets::residual_smoothing::ResidualSmoothing;
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_deepcloth");

fn run(args: &[&str]) -> String {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "deepcloth {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn eval_lines(data: &str, model: &str, extra: &[&str]) -> Vec<serde_json::Value> {
    let mut args = vec![
        "eval", "animnet", "--data", data, "--model", model, "--split", "all", "--json",
    ];
    args.extend_from_slice(extra);
    run(&args)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Every garment's deformed vertices after three frames of a two-character crowd at 64²,
/// deformed by the AnimNet in `model` or by skinning.
fn neural_vertices(model: &Path, neural: bool) -> Vec<Vec<glam::Vec3>> {
    neural_vertices_smoothed(model, neural, ResidualSmoothing::uniform(0.0), 3)
}

/// The same with the residual smoothed (`keep`), after `frames` frames.
fn neural_vertices_smoothed(
    model: &Path,
    neural: bool,
    keep: ResidualSmoothing,
    frames: usize,
) -> Vec<Vec<glam::Vec3>> {
    crowd_vertices(model, neural, keep, frames, false)
}

/// The same on burn's forward pass instead of the CPU kernels when `burn_forward`.
fn crowd_vertices(
    model: &Path,
    neural: bool,
    keep: ResidualSmoothing,
    frames: usize,
    burn_forward: bool,
) -> Vec<Vec<glam::Vec3>> {
    use deepcloth_systems::crowd::{CrowdAssets, crowd_app, plan_crowd, spawn_crowd};
    use deepcloth_systems::neural_deform::NeuralDeformer;
    use deepcloth_systems::*;
    let body_model = deepcloth::body::BodyModel::load_default().unwrap();
    let plan = plan_crowd(2, 4).unwrap();
    let res = deepcloth::uv::MapResolution::R64;
    let assets = CrowdAssets::load(&body_model, &plan, res).unwrap();
    let config = RuntimeConfig {
        map_resolution: res,
        ..RuntimeConfig::default()
    };
    let deformer: Box<dyn GarmentDeformer> = if neural {
        let m = deepcloth_nets::animnet_eval::AnimModel::load(model, &burn::tensor::Device::flex())
            .unwrap();
        assert!(m.on_cpu_kernels(), "flex runs AnimNet on the CPU kernels");
        let m = if burn_forward { m.with_burn_cpu() } else { m };
        Box::new(
            NeuralDeformer::new(m)
                .unwrap()
                .with_smoothing(keep)
                .unwrap(),
        )
    } else {
        Box::new(SkinnedDeformer)
    };
    let mut app = crowd_app(&body_model, config, ActiveDeformer(deformer));
    let entities = spawn_crowd(app.world_mut(), &plan, &assets).unwrap();
    deepcloth_systems::crowd_run::run_crowd(&mut app, &entities, 0, frames, None, &[], |_| {});
    let w = app.world();
    entities
        .characters
        .iter()
        .flat_map(|(_, gs)| gs.iter())
        .map(|&g| {
            let fault = &w.get::<GarmentFault>(g).unwrap().0;
            assert!(fault.is_none(), "{fault:?}");
            w.get::<GarmentVertices>(g).unwrap().0.clone()
        })
        .collect()
}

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
    let rt = deepcloth::motion::Retargeter::new(
        &bvh,
        deepcloth::motion::JointMap::detect(&bvh),
        &body.skeleton,
    )
    .unwrap();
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
fn a_tiny_dataset_trains_and_evaluates_and_untrained_is_the_skinned_baseline() {
    let root = std::env::temp_dir().join(format!("dc-animnet-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let data = root.join("data");
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/cc_base_002_01_first16.bvh");
    let d = data.to_str().unwrap();
    let dataset = |out: &str, samples: &str, seed: &str| {
        run(&[
            "dataset",
            "--out",
            out,
            "--garments",
            "style/upper_train_0000,style/lower_train_0000",
            "--clips",
            fixture.to_str().unwrap(),
            "--sample",
            samples,
            "--random-share",
            "0.3",
            "--frames",
            "3",
            "--shapes",
            "2",
            "--seed",
            seed,
        ])
    };
    dataset(d, "10", "3");
    // A second part, drawn with another seed, trains beside the first.
    let more = root.join("more");
    let m = more.to_str().unwrap();
    dataset(m, "4", "4");

    let train = |data: &str, out: &Path, steps: &str, lr: &str, extra: &[&str]| {
        let mut args = vec![
            "train",
            "animnet",
            "--data",
            data,
            "--out",
            out.to_str().unwrap(),
            "--steps",
            steps,
            "--batch",
            "4",
            "--lr",
            lr,
            "--val-samples",
            "3",
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    // One step at a negligible rate: the network is still its zero-headed start. It reads the
    // body's position and motion maps, so their path through training, eval and the runtime is
    // covered.
    let untrained = root.join("untrained");
    train(d, &untrained, "1", "1e-12", &["--motion", "--positions"]);
    let run_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(untrained.join("run.json")).unwrap())
            .unwrap();
    assert_eq!(run_json["net"]["motion"], true);
    assert_eq!(run_json["net"]["positions"], true);
    // The PointNet baseline, untrained likewise, is the skinned garment too.
    let pointnet = root.join("pointnet");
    run(&[
        "train",
        "pointnet",
        "--data",
        d,
        "--out",
        pointnet.to_str().unwrap(),
        "--steps",
        "1",
        "--batch",
        "4",
        "--lr",
        "1e-12",
        "--points",
        "64",
        "--val-samples",
        "3",
    ]);
    let per_frame = root.join("per_frame.jsonl");
    let lines = eval_lines(
        d,
        untrained.to_str().unwrap(),
        &[
            "--pointnet",
            pointnet.to_str().unwrap(),
            "--per-frame",
            per_frame.to_str().unwrap(),
        ],
    );
    assert!(!lines.is_empty());
    // By frame, too, the untrained network is the skinned garment.
    let rows: Vec<serde_json::Value> = std::fs::read_to_string(&per_frame)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(rows.iter().any(|r| r["frame"] == 0) && rows.iter().any(|r| r["frame"] == 1));
    for r in &rows {
        let (a, s) = (
            r["animnet_mean_mm"].as_f64().unwrap(),
            r["skinned_mean_mm"].as_f64().unwrap(),
        );
        assert!(s > 1.0 && (a - s).abs() < 0.01, "{r}");
        assert!(r["vertices"].as_u64().unwrap() > 0, "{r}");
    }
    for l in &lines {
        for key in [
            "kind",
            "motion",
            "sequences",
            "animnet_mean_mm",
            "animnet_p95_mm",
            "pointnet_mean_mm",
            "skinned_mean_mm",
            "temporal_noise_mm",
            "skinned_temporal_noise_mm",
            "temporal_noise_raw_mm",
            "skinned_temporal_noise_raw_mm",
            "penetration_before",
            "penetration_after",
        ] {
            assert!(l.get(key).is_some(), "{key} missing in {l}");
        }
        // The untrained residual net is the skinned garment, so the two noises are one, both
        // after the collision resolve and before it.
        for (net, skin) in [
            ("temporal_noise_mm", "skinned_temporal_noise_mm"),
            ("temporal_noise_raw_mm", "skinned_temporal_noise_raw_mm"),
        ] {
            let (n, s) = (l[net].as_f64().unwrap(), l[skin].as_f64().unwrap());
            assert!((n - s).abs() < 1e-6, "{net} {n} against {skin} {s}: {l}");
        }
        let (a, s) = (
            l["animnet_mean_mm"].as_f64().unwrap(),
            l["skinned_mean_mm"].as_f64().unwrap(),
        );
        assert!(s > 1.0, "{l}");
        assert!(
            (a - s).abs() < 0.01,
            "untrained {a} mm against skinned {s} mm: {l}"
        );
        let p = l["pointnet_mean_mm"].as_f64().unwrap();
        assert!(
            (p - s).abs() < 0.01,
            "untrained PointNet {p} mm against skinned {s} mm: {l}"
        );
        assert!(
            l["penetration_after"].as_f64().unwrap() <= l["penetration_before"].as_f64().unwrap()
        );
    }
    // In the runtime: the untrained neural deformer animates a crowd as skinning does (real
    // outfits; the skirt-free crowd is all body-UV garments).
    let neural = neural_vertices(&untrained, true);
    let skinned = neural_vertices(&untrained, false);
    assert_eq!(neural.len(), skinned.len());
    for (a, b) in neural.iter().zip(&skinned) {
        let gap = a
            .iter()
            .zip(b)
            .map(|(x, y)| x.distance(*y))
            .fold(0.0f32, f32::max);
        assert!(
            gap < 1e-4,
            "the untrained neural deformer is {gap} m from skinning"
        );
    }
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
    // Each of the three occlusions for InferNet and for the direct projection, and the three
    // references.
    assert_eq!(lines.len(), 9, "{lines:?}");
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
        against.len() == 9 && against.iter().all(|l| l["reference"] == "default_body"),
        "{against:?}"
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
    // Forty steps on both parts: the training loss comes down.
    let trained = root.join("trained");
    let both = format!("{d},{m}");
    let out = train(&both, &trained, "40", "1e-3", &[]);
    assert!(out.contains(m), "{out}");
    let metrics: Vec<serde_json::Value> = std::fs::read_to_string(trained.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let (first, last) = (
        metrics[0]["train_mm"].as_f64().unwrap(),
        metrics.last().unwrap()["train_mm"].as_f64().unwrap(),
    );
    assert!(last < first, "training loss {first} -> {last} mm");
    assert!(trained.join("loss.png").exists() && trained.join("model.bpk").exists());
    // A model of one kind warm-started from the model of every kind: at a negligible rate it
    // is the source on that kind, and `run.json` names the source's weights.
    let lower = root.join("trained_lower");
    let source = trained.to_str().unwrap();
    train(
        d,
        &lower,
        "1",
        "1e-12",
        &["--kind", "lower", "--init-from", source],
    );
    let named: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(lower.join("run.json")).unwrap()).unwrap();
    assert_eq!(named["init_from"]["model"], source, "{named}");
    assert_eq!(
        named["init_from"]["model_sha256"].as_str().unwrap().len(),
        64
    );
    let of_kind = |model: &Path| -> Vec<(String, f64)> {
        eval_lines(d, model.to_str().unwrap(), &[])
            .iter()
            .filter(|l| l["kind"] == "lower")
            .map(|l| {
                (
                    l["motion"].to_string(),
                    l["animnet_mean_mm"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let (from, warmed) = (of_kind(&trained), of_kind(&lower));
    assert!(!from.is_empty() && from.len() == warmed.len());
    for ((m, a), (_, b)) in from.iter().zip(&warmed) {
        assert!(
            (a - b).abs() < 0.01,
            "{m}: source {a} mm, warm start {b} mm"
        );
    }
    assert!(
        eval_lines(d, lower.to_str().unwrap(), &[])
            .iter()
            .all(|l| l["kind"] == "lower"),
        "a lower-garment model evaluates only trousers"
    );
    // Another network than the source's is refused, naming the source.
    let refused = Command::new(BIN)
        .args([
            "train",
            "animnet",
            "--data",
            d,
            "--steps",
            "1",
            "--positions",
        ])
        .args(["--init-from", source, "--out"])
        .arg(root.join("never_lower"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && stderr.contains("another network") && stderr.contains(source),
        "{stderr}"
    );
    std::fs::remove_dir_all(root).ok();
}

#[test]
fn the_shipped_animnet_animates_a_crowd_without_faults() {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/animnet");
    let neural = neural_vertices(&shipped, true);
    let skinned = neural_vertices(&shipped, false);
    assert_eq!(neural.len(), skinned.len());
    for (a, b) in neural.iter().zip(&skinned) {
        assert_eq!(a.len(), b.len());
        assert!(a.iter().all(|p| p.is_finite()));
        // A trained correction, but a garment still on its body: the simulated garments of the
        // data lie up to a few decimetres from their skinned selves, never half a metre.
        let far = a
            .iter()
            .zip(b)
            .map(|(x, y)| x.distance(*y))
            .fold(0.0f32, f32::max);
        assert!(far < 0.5, "a vertex {far} m from its skinned place");
    }
}

#[test]
fn the_cpu_kernels_animate_the_shipped_crowd_as_burns_forward_does() {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/animnet");
    let kernels = crowd_vertices(&shipped, true, ResidualSmoothing::DEFAULT, 3, false);
    let burn = crowd_vertices(&shipped, true, ResidualSmoothing::DEFAULT, 3, true);
    let gap = kernels
        .iter()
        .flatten()
        .zip(burn.iter().flatten())
        .map(|(x, y)| x.distance(*y))
        .fold(0.0f32, f32::max);
    println!("kernels against burn: {gap} m at most");
    assert_eq!(
        kernels.iter().flatten().count(),
        burn.iter().flatten().count()
    );
    assert!(gap < 1e-5, "a vertex {gap} m apart");
}

#[test]
fn residual_smoothing_leaves_a_garments_first_frame_and_blends_the_next() {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/animnet");
    let gap = |a: &[Vec<glam::Vec3>], b: &[Vec<glam::Vec3>]| {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .map(|(x, y)| x.distance(*y))
            .fold(0.0f32, f32::max)
    };
    let none = ResidualSmoothing::uniform(0.0);
    let half = ResidualSmoothing::uniform(0.5);
    let first = gap(
        &neural_vertices_smoothed(&shipped, true, none, 1),
        &neural_vertices_smoothed(&shipped, true, half, 1),
    );
    assert_eq!(
        first, 0.0,
        "nothing to blend with on a garment's first frame"
    );
    let unsmoothed = neural_vertices_smoothed(&shipped, true, none, 3);
    let later = gap(
        &unsmoothed,
        &neural_vertices_smoothed(&shipped, true, half, 3),
    );
    assert!(
        later > 1e-5 && later < 0.2,
        "smoothing moved a vertex {later} m"
    );
    // Each kind's share reaches its own garments only. The crowd wears no skirt, so the skirts'
    // share alone moves nothing and the other kinds' shares move as much as every share does;
    // a top's share alone and a lower garment's alone each move something.
    use deepcloth::garment::GarmentKind;
    let moved = |keep: ResidualSmoothing| {
        gap(
            &unsmoothed,
            &neural_vertices_smoothed(&shipped, true, keep, 3),
        )
    };
    let none_but = |kind: GarmentKind| none.with(kind, 0.5);
    assert_eq!(
        moved(none_but(GarmentKind::Skirt)),
        0.0,
        "the skirts' share moved a garment"
    );
    assert_eq!(
        moved(half.with(GarmentKind::Skirt, 0.0)),
        later,
        "the worn kinds' shares are what smooth their garments"
    );
    for kind in [GarmentKind::Upper, GarmentKind::Lower] {
        assert!(
            moved(none_but(kind)) > 1e-5,
            "{kind:?}'s share moved nothing"
        );
    }
    let shipped_model =
        deepcloth_nets::animnet_eval::AnimModel::load(&shipped, &burn::tensor::Device::flex())
            .unwrap();
    let refused = deepcloth_systems::neural_deform::NeuralDeformer::new(shipped_model)
        .unwrap()
        .with_smoothing(ResidualSmoothing::DEFAULT.with(GarmentKind::Skirt, 1.0));
    assert!(
        refused.is_err(),
        "keeping all of the last residual would freeze it"
    );
}

#[test]
fn an_untrained_skirt_model_is_skinning_in_eval_and_in_the_deformer() {
    use deepcloth_systems::GarmentDeformer;
    use deepcloth_systems::neural_deform::NeuralDeformer;
    let root = std::env::temp_dir().join(format!("dc-animnet-skirt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let data = root.join("data");
    let d = data.to_str().unwrap();
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/cc_base_002_01_first16.bvh");
    run(&[
        "dataset",
        "--out",
        d,
        "--garments",
        "style/skirt_train_0000",
        "--clips",
        fixture.to_str().unwrap(),
        "--sample",
        "3",
        "--random-share",
        "0.3",
        "--frames",
        "3",
        "--shapes",
        "1",
        "--seed",
        "3",
    ]);
    let model = root.join("skirt");
    run(&[
        "train",
        "animnet",
        "--data",
        d,
        "--kind",
        "skirt",
        "--out",
        model.to_str().unwrap(),
        "--steps",
        "1",
        "--batch",
        "2",
        "--lr",
        "1e-12",
        "--val-samples",
        "2",
    ]);
    let run_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("run.json")).unwrap()).unwrap();
    assert_eq!(
        run_json["net"]["garment_channels"], 4,
        "skirts read their cylinder's position map"
    );
    let lines = eval_lines(d, model.to_str().unwrap(), &[]);
    assert!(!lines.is_empty());
    for l in &lines {
        assert_eq!(l["kind"], "skirt");
        let (a, s) = (
            l["animnet_mean_mm"].as_f64().unwrap(),
            l["skinned_mean_mm"].as_f64().unwrap(),
        );
        assert!(s > 1.0, "{l}");
        assert!(
            (a - s).abs() < 0.01,
            "untrained {a} mm against skinned {s} mm: {l}"
        );
        assert!(l["map_ceiling_mm"].as_f64().unwrap() < s, "{l}");
    }

    // The deformer takes the skirt on its cylinder and, untrained, gives the skinned skirt.
    let body_model = deepcloth::body::BodyModel::load_default().unwrap();
    let body = body_model.shape(&Default::default()).unwrap();
    let surface = deepcloth::garment::BodySurface::new(&body_model, &body);
    let prep = deepcloth::garment::prepare("style/skirt_train_0000", &body_model, &body, &surface)
        .unwrap()
        .remove(0);
    let bvh = deepcloth::motion::Bvh::read(&fixture).unwrap();
    let retarget = deepcloth::motion::Retargeter::new(
        &bvh,
        deepcloth::motion::JointMap::detect(&bvh),
        &body.skeleton,
    )
    .unwrap();
    let pose = retarget.pose(&bvh, 8).unwrap();
    let posed = body
        .pose(&pose, deepcloth::body::SkinningMethod::Linear)
        .unwrap();
    let raster = deepcloth::uv::BodyUvRaster::new(&body_model, deepcloth::uv::MapResolution::R64);
    let maps = raster.render_new(&body_model, &posed);
    let anim = deepcloth_nets::animnet_eval::AnimModel::load(&model, &burn::tensor::Device::flex())
        .unwrap();
    let mut deformer = NeuralDeformer::new(anim).unwrap();
    let mut world = deepcloth_systems::bevy_ecs::world::World::new();
    let input = deepcloth_systems::DeformInput {
        entity: world.spawn_empty().id(),
        body_entity: world.spawn_empty().id(),
        garment: &prep,
        body: &body,
        posed: &posed,
        model: &body_model,
        maps: &maps,
        plan: None,
        dt: 1.0 / 30.0,
    };
    let out = deformer.deform(&[input]).remove(0).unwrap();
    let skinned = prep.skinned(&body, &posed.skeleton);
    let gap = out
        .iter()
        .zip(&skinned)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0f32, f32::max);
    assert!(
        gap < 1e-4,
        "the untrained skirt model is {gap} m from skinning"
    );
    assert_eq!(
        deformer.states(),
        1,
        "the skirt's cylinder and rest map are cached"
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
    let root = std::env::temp_dir().join(format!("dc-shipped-infer-{kind}-{}", std::process::id()));
    std::fs::create_dir_all(&root).unwrap();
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
    std::fs::remove_dir_all(root).ok();
}
