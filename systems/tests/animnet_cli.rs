//! AnimNet end to end through the command line on a tiny sampled dataset: `dataset --sample`,
//! `train animnet`, `eval animnet`. An untrained residual network is exactly the skinning
//! baseline (its head starts at zero), and a few steps of training lower the loss.

mod common;

use common::{BIN, fresh_dir, run, tiny_dataset};
use deepcloth_nets::residual_smoothing::ResidualSmoothing;
use std::path::Path;
use std::process::Command;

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

/// `deepcloth train animnet` on `data` into `out`: `steps` steps of 4 at rate `lr`, then
/// `extra`; its standard output.
fn train_animnet(data: &str, out: &Path, steps: &str, lr: &str, extra: &[&str]) -> String {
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
}

/// A training run's first and last training loss, mm (its `metrics.jsonl`).
fn first_and_last_training_mm(run: &Path) -> (f64, f64) {
    let metrics: Vec<serde_json::Value> = std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (
        metrics[0]["train_mm"].as_f64().unwrap(),
        metrics.last().unwrap()["train_mm"].as_f64().unwrap(),
    )
}

/// The largest distance between matching vertices of two crowds' garments, m.
fn max_gap(a: &[Vec<glam::Vec3>], b: &[Vec<glam::Vec3>]) -> f32 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| x.distance(*y))
        .fold(0.0f32, f32::max)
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
        let m =
            deepcloth_nets::animnet_model::AnimModel::load(model, &burn::tensor::Device::flex())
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

#[test]
fn a_tiny_dataset_trains_and_evaluates_and_untrained_is_the_skinned_baseline() {
    let root = fresh_dir("dc-animnet-cli");
    let data = root.join("data");
    let d = data.to_str().unwrap();
    tiny_dataset(&data, "10", "3");
    // A second part, drawn with another seed, trains beside the first.
    let more = root.join("more");
    let m = more.to_str().unwrap();
    tiny_dataset(&more, "4", "4");

    let train = train_animnet;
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
    let per_sequence = root.join("per_sequence.jsonl");
    let lines = eval_lines(
        d,
        untrained.to_str().unwrap(),
        &[
            "--pointnet",
            pointnet.to_str().unwrap(),
            "--per-frame",
            per_frame.to_str().unwrap(),
            "--per-sequence",
            per_sequence.to_str().unwrap(),
        ],
    );
    assert!(!lines.is_empty());
    // One line a sequence, which pool (weighted by their vertex-frames) into the kind's line.
    let seqs: Vec<serde_json::Value> = std::fs::read_to_string(&per_sequence)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    for all in lines.iter().filter(|l| l["motion"] == "all") {
        let mine: Vec<_> = seqs.iter().filter(|s| s["kind"] == all["kind"]).collect();
        assert_eq!(
            mine.len() as u64,
            all["sequences"].as_u64().unwrap(),
            "{all}"
        );
        for key in ["animnet_mean_mm", "skinned_mean_mm", "pointnet_mean_mm"] {
            if all[key].is_null() {
                continue; // no baseline for this kind
            }
            let (mut sum, mut n) = (0.0, 0.0);
            for s in &mine {
                assert!(s["garment"].is_string() && s["index"].is_u64(), "{s}");
                assert!(s["motion"].is_string(), "{s}");
                let w = s["vertex_frames"].as_f64().unwrap();
                sum += s[key].as_f64().unwrap() * w;
                n += w;
            }
            let pooled = all[key].as_f64().unwrap();
            assert!(
                (sum / n - pooled).abs() < 1e-6 * pooled.max(1.0),
                "{key}: {} against {all}",
                sum / n
            );
        }
    }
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
    let gap = max_gap(&neural, &skinned);
    assert!(
        gap < 1e-4,
        "the untrained neural deformer is {gap} m from skinning"
    );
    // Forty steps on both parts: the training loss comes down.
    let trained = root.join("trained");
    let both = format!("{d},{m}");
    let out = train(&both, &trained, "40", "1e-3", &[]);
    assert!(out.contains(m), "{out}");
    let (first, last) = first_and_last_training_mm(&trained);
    assert!(last < first, "training loss {first} -> {last} mm");
    assert!(trained.join("loss.png").exists() && trained.join("model.bpk").exists());
    // An ensemble of the model with itself is the model; one with a network that reads other
    // inputs (the untrained one reads position and motion maps) is refused, naming it.
    let alone = eval_lines(d, trained.to_str().unwrap(), &[]);
    let twice = format!("{},{}", trained.display(), trained.display());
    assert_eq!(eval_lines(d, &twice, &[]), alone);
    let mixed = Command::new(BIN)
        .args(["eval", "animnet", "--data", d, "--split", "all", "--model"])
        .arg(format!("{},{}", trained.display(), untrained.display()))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&mixed.stderr);
    assert!(
        !mixed.status.success()
            && stderr.contains("ensemble")
            && stderr.contains(untrained.to_str().unwrap()),
        "{stderr}"
    );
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
    let gap = max_gap(&kernels, &burn);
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
    let none = ResidualSmoothing::uniform(0.0);
    let half = ResidualSmoothing::uniform(0.5);
    let first = max_gap(
        &neural_vertices_smoothed(&shipped, true, none, 1),
        &neural_vertices_smoothed(&shipped, true, half, 1),
    );
    assert_eq!(
        first, 0.0,
        "nothing to blend with on a garment's first frame"
    );
    let unsmoothed = neural_vertices_smoothed(&shipped, true, none, 3);
    let later = max_gap(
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
        max_gap(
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
        deepcloth_nets::animnet_model::AnimModel::load(&shipped, &burn::tensor::Device::flex())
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
    let root = fresh_dir("dc-animnet-skirt");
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
        // The error's two parts bound it (triangle inequality) and each is at most it.
        let (st, dy) = (
            l["animnet_static_mm"].as_f64().unwrap(),
            l["animnet_dynamic_mm"].as_f64().unwrap(),
        );
        assert!(st + dy >= a - 1e-6 && st <= a + 1e-6, "{l}");
        assert!(
            (l["skinned_static_mm"].as_f64().unwrap() - st).abs() < 0.01,
            "{l}"
        );
    }

    // The deformer takes the skirt on its cylinder and, untrained, gives the skinned skirt.
    let body_model = deepcloth::body::BodyModel::load_default().unwrap();
    let body = body_model.shape(&Default::default()).unwrap();
    let surface = deepcloth::garment::BodySurface::new(&body_model, &body);
    let prep = deepcloth::garment::prepare("style/skirt_train_0000", &body_model, &body, &surface)
        .unwrap()
        .remove(0);
    let bvh = deepcloth::motion::Bvh::read(&fixture).unwrap();
    let retarget = deepcloth::motion::Retargeter::for_clip(&bvh, &body.skeleton).unwrap();
    let pose = retarget.pose(&bvh, 8).unwrap();
    let posed = body
        .pose(&pose, deepcloth::body::SkinningMethod::Linear)
        .unwrap();
    let raster = deepcloth::uv::BodyUvRaster::new(&body_model, deepcloth::uv::MapResolution::R64);
    let maps = raster.render_new(&body_model, &posed);
    let anim =
        deepcloth_nets::animnet_model::AnimModel::load(&model, &burn::tensor::Device::flex())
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
fn an_autoregressive_model_trains_on_its_own_last_frame_and_runs_frame_by_frame() {
    let root = fresh_dir("dc-animnet-previous");
    let data = root.join("data");
    let d = data.to_str().unwrap();
    tiny_dataset(&data, "6", "5");
    let train =
        |out: &Path, steps: &str, lr: &str| train_animnet(d, out, steps, lr, &["--previous"]);
    // Zero-headed, the network reads its own last residual (zero) and adds nothing: the
    // frame-by-frame evaluation and the runtime are the skinned garment.
    let untrained = root.join("untrained");
    let said = train(&untrained, "1", "1e-12");
    assert!(said.contains("the previous frame"), "{said}");
    let run_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(untrained.join("run.json")).unwrap())
            .unwrap();
    assert_eq!(run_json["net"]["previous"], true);
    for l in eval_lines(d, untrained.to_str().unwrap(), &["--anim-smooth", "0"]) {
        let (a, s) = (
            l["animnet_mean_mm"].as_f64().unwrap(),
            l["skinned_mean_mm"].as_f64().unwrap(),
        );
        assert!(s > 1.0 && (a - s).abs() < 0.01, "{l}");
    }
    let none = ResidualSmoothing::uniform(0.0);
    let skinned = crowd_vertices(&untrained, false, none, 3, false);
    let still = max_gap(&crowd_vertices(&untrained, true, none, 3, false), &skinned);
    assert!(
        still < 1e-4,
        "the untrained model is {still} m from skinning"
    );
    // Trained, with the pushforward on every batch: the loss comes down, the evaluation's
    // rollout is finite and moves off skinning, and so does the crowd, without faults (which
    // `crowd_vertices` asserts), on the CPU kernels as on burn's forward pass.
    let trained = root.join("trained");
    train(&trained, "30", "1e-3");
    let (first, last) = first_and_last_training_mm(&trained);
    assert!(last < first, "training loss {first} -> {last} mm");
    let lines = eval_lines(d, trained.to_str().unwrap(), &[]);
    assert!(!lines.is_empty());
    assert!(
        lines.iter().any(|l| {
            let a = l["animnet_mean_mm"].as_f64().unwrap();
            a.is_finite() && (a - l["skinned_mean_mm"].as_f64().unwrap()).abs() > 0.01
        }),
        "{lines:?}"
    );
    let kernels = crowd_vertices(&trained, true, none, 3, false);
    let moved = max_gap(&kernels, &skinned);
    assert!(moved > 1e-4 && moved.is_finite(), "moved {moved} m");
    let burn = max_gap(&kernels, &crowd_vertices(&trained, true, none, 3, true));
    assert!(
        burn < 1e-4,
        "the kernels are {burn} m from burn's forward pass"
    );
    std::fs::remove_dir_all(root).ok();
}

#[test]
fn a_loss_weighted_by_vertices_is_recorded_and_trains() {
    let root = fresh_dir("dc-animnet-vertex-weights");
    let data = root.join("data");
    let d = data.to_str().unwrap();
    tiny_dataset(&data, "6", "5");
    let by_texels = root.join("texels");
    let by_vertices = root.join("vertices");
    train_animnet(d, &by_texels, "30", "1e-3", &[]);
    let said = train_animnet(d, &by_vertices, "30", "1e-3", &["--vertex-weights"]);
    assert!(said.contains("loss by vertices"), "{said}");
    let run_json = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap()
    };
    assert_eq!(run_json(&by_vertices)["train"]["vertex_weights"], true);
    assert_eq!(run_json(&by_texels)["train"]["vertex_weights"], false);
    let (first, last) = first_and_last_training_mm(&by_vertices);
    assert!(last < first, "training loss {first} -> {last} mm");
    // The same seed and batches, weighed otherwise: the loss of the first steps moves.
    let (by_texels_first, _) = first_and_last_training_mm(&by_texels);
    assert!(
        (by_texels_first - first).abs() > 1e-3,
        "{by_texels_first} mm by texels, {first} by vertices"
    );
    // A run is resumed with its own loss only.
    let refused = Command::new(BIN)
        .args(["train", "animnet", "--data", d, "--out"])
        .arg(&by_texels)
        .args([
            "--steps",
            "20",
            "--batch",
            "4",
            "--lr",
            "1e-3",
            "--val-samples",
            "3",
        ])
        .args(["--resume", "--vertex-weights"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && stderr.contains("same arguments"),
        "{stderr}"
    );
    std::fs::remove_dir_all(root).ok();
}

#[test]
fn a_recurrent_model_trains_on_sequences_in_parts_and_is_evaluated_in_order() {
    let root = fresh_dir("dc-animnet-recurrent");
    let data = root.join("data");
    let d = data.to_str().unwrap();
    tiny_dataset(&data, "6", "5");
    let recurrent = ["--recurrent", "4"];
    // Zero-headed (and with its state's projection at zero), the untrained network is the
    // skinned garment in the evaluation's in-order pass too.
    let untrained = root.join("untrained");
    let said = train_animnet(d, &untrained, "1", "1e-12", &recurrent);
    assert!(said.contains("4-channel recurrent state"), "{said}");
    let run_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(untrained.join("run.json")).unwrap())
            .unwrap();
    assert_eq!(run_json["net"]["recurrent"], 4);
    for l in eval_lines(d, untrained.to_str().unwrap(), &["--anim-smooth", "0"]) {
        let (a, s) = (
            l["animnet_mean_mm"].as_f64().unwrap(),
            l["skinned_mean_mm"].as_f64().unwrap(),
        );
        assert!(s > 1.0 && (a - s).abs() < 0.01, "{l}");
    }
    // Trained on parts of one frame (each from the state the part before left): the loss
    // comes down and the evaluation moves off skinning.
    let trained = root.join("trained");
    let mut args = recurrent.to_vec();
    args.extend(["--chunk-frames", "1"]);
    train_animnet(d, &trained, "30", "1e-3", &args);
    let (first, last) = first_and_last_training_mm(&trained);
    assert!(last < first, "training loss {first} -> {last} mm");
    let lines = eval_lines(d, trained.to_str().unwrap(), &[]);
    assert!(
        !lines.is_empty()
            && lines
                .iter()
                .all(|l| l["animnet_mean_mm"].as_f64().unwrap().is_finite())
            && lines.iter().any(|l| {
                let a = l["animnet_mean_mm"].as_f64().unwrap();
                (a - l["skinned_mean_mm"].as_f64().unwrap()).abs() > 0.01
            }),
        "{lines:?}"
    );
    // A feed-forward network on the same batches (its control) trains too.
    let control = root.join("control");
    let said = train_animnet(d, &control, "6", "1e-3", &["--chunk-frames", "1"]);
    assert!(said.contains("steps of 4 sequences"), "{said}");
    // Parts that do not divide the sequences (3 frames) are refused, and so is the model by
    // the runtime, which keeps no state a garment yet.
    let refused = Command::new(BIN)
        .args(["train", "animnet", "--data", d, "--out"])
        .arg(root.join("uneven"))
        .args(["--steps", "2", "--batch", "2", "--recurrent", "4"])
        .args(["--chunk-frames", "2"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && stderr.contains("do not divide"),
        "{stderr}"
    );
    let model =
        deepcloth_nets::animnet_model::AnimModel::load(&trained, &burn::tensor::Device::flex())
            .unwrap();
    let err = deepcloth_systems::neural_deform::NeuralDeformer::new(model).unwrap_err();
    assert!(err.to_string().contains("recurrent"), "{err}");
    std::fs::remove_dir_all(root).ok();
}
