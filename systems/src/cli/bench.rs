//! `deepcloth bench`: the crowd's throughput, one JSON line a crowd size. With several sizes,
//! each runs in a child process of its own (so that its peak memory is its own), and `--plot`
//! draws the scaling curve.

use crate::crowd::{CrowdAssets, CrowdPools, DeformKind, crowd_app, plan_crowd_from, spawn_crowd};
use crate::crowd_run::{peak_rss_mb, run_crowd};
use crate::resources::RuntimeConfig;
use clap::Args;
use deepcloth::body::BodyModel;
use deepcloth::uv::MapResolution;
use deepcloth::{Error, Result};
use serde_json::{Value, json};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Characters: one count, or a comma-separated list (each run in its own process).
    #[arg(long, default_value = "16")]
    pub characters: String,
    /// Timed frames (30 fps), every one with a new pose.
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Untimed frames first (the simulated deformer drapes its garments on the first one).
    #[arg(long, default_value_t = 1)]
    pub warmup: usize,
    /// Garment deformation: skin, sim or neural (a comma-separated list runs each).
    #[arg(long, default_value = "skin")]
    pub deform: String,
    /// AnimNet's model folders, comma-separated (one for the body-UV kinds, one for skirts,
    /// say), for `--deform neural`.
    #[arg(long, value_delimiter = ',', default_value = crate::crowd::DEFAULT_ANIM_MODEL)]
    pub anim_model: Vec<PathBuf>,
    /// Parts of AnimNet's batch burn runs at once, one a thread (0: one a thread of the pool;
    /// 1: one forward pass that burn spreads over the threads), with `--anim-burn`.
    #[arg(long, default_value_t = 0)]
    pub anim_shards: usize,
    /// Run AnimNet on burn's forward pass, not the CPU kernels (same maps, for comparisons).
    #[arg(long)]
    pub anim_burn: bool,
    /// The share of a garment's last AnimNet residual kept each frame (0: none), one for every
    /// kind or `kind=K` pairs over the default.
    #[arg(long, default_value_t = crate::crowd::DEFAULT_ANIM_SMOOTH, value_parser = crate::cli::common::smoothing)]
    pub anim_smooth: deepcloth_nets::residual_smoothing::ResidualSmoothing,
    /// Body map resolution (64, 128, 256; default 128, or the model's for `neural`).
    #[arg(long)]
    pub res: Option<usize>,
    /// Seed of the crowd's plan.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Clips the characters play, comma-separated: names in assets/poses or BVH files of any
    /// rig (default: 01_01, 01_03 and Boxing_Toes).
    #[arg(long, value_delimiter = ',')]
    pub clips: Vec<String>,
    /// Print JSON lines only (no human summary).
    #[arg(long)]
    pub json: bool,
    /// With several sizes, run the simulated pipeline only up to this many characters (it is
    /// about thirty times slower than skinning).
    #[arg(long, default_value_t = 64)]
    pub sim_up_to: usize,
    /// Write the scaling plot (garment-frames/s and µs a garment-frame against characters).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

impl BenchArgs {
    /// The arguments of the child process that benches `n` characters with `deform`: every
    /// setting of this run, for one size and one deformer.
    fn child_args(&self, n: usize, deform: DeformKind) -> Vec<String> {
        let mut v: Vec<String> = [
            "bench",
            "--json",
            "--characters",
            &n.to_string(),
            "--frames",
            &self.frames.to_string(),
            "--warmup",
            &self.warmup.to_string(),
            "--deform",
            deform.name(),
            "--seed",
            &self.seed.to_string(),
            "--anim-shards",
            &self.anim_shards.to_string(),
            "--anim-smooth",
            &self.anim_smooth.to_string(),
        ]
        .map(String::from)
        .to_vec();
        let models: Vec<String> = self
            .anim_model
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        v.extend(["--anim-model".into(), models.join(",")]);
        if let Some(r) = self.res {
            v.extend(["--res".into(), r.to_string()]);
        }
        if !self.clips.is_empty() {
            v.extend(["--clips".into(), self.clips.join(",")]);
        }
        if self.anim_burn {
            v.push("--anim-burn".into());
        }
        v
    }

    /// How the neural deformer runs.
    fn neural(&self) -> crate::crowd::NeuralOptions {
        crate::crowd::NeuralOptions {
            shards: self.anim_shards,
            smooth: self.anim_smooth,
            burn_forward: self.anim_burn,
        }
    }
}

fn one(n: usize, deform: DeformKind, a: &BenchArgs) -> Result<Value> {
    let deformer = deform.deformer(&a.anim_model, a.neural())?;
    let res_texels = crate::crowd::map_resolution(deform, a.res, &a.anim_model)?;
    let res = MapResolution::from_texels(res_texels)?;
    let t0 = Instant::now();
    let model = BodyModel::load_default()?;
    let pools = CrowdPools {
        clips: a.clips.clone(),
        ..CrowdPools::default()
    };
    let plan = plan_crowd_from(n, a.seed, &pools)?;
    let assets = CrowdAssets::load(&model, &plan, res)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let config = RuntimeConfig {
        map_resolution: res,
        ..RuntimeConfig::default()
    };
    let mut app = crowd_app(&model, config, deformer);
    let crowd = spawn_crowd(app.world_mut(), &plan, &assets)?;
    let t1 = Instant::now();
    let stats = run_crowd(&mut app, &crowd, a.warmup, a.frames, None, &[], |_| {});
    let run_s = t1.elapsed().as_secs_f64();
    let ms = stats.stage_ms;
    let decode = decode_phases(&app, &crowd, deform, a)?;
    Ok(json!({
        "characters": n,
        "garments": stats.garments,
        "frames": a.frames,
        "deform": deform,
        "res": res_texels,
        "stage_ms": {"pose_update": ms[0], "normal_map": ms[1], "decode": ms[2], "collision": ms[3], "mesh_rebuild": ms[4]},
        "decode_phases": decode,
        "garment_frames_per_s": stats.garment_frames_per_s,
        "us_per_garment_frame": 1e6 / stats.garment_frames_per_s.max(1e-12),
        "peak_rss_mb": peak_rss_mb(),
        "penetration_after": stats.penetration_after,
        "moved_by_collision": stats.moved_by_collision,
        "layer_penetration_after": stats.layer_penetration_after,
        "faults": stats.faults,
        "fault_reasons": stats.fault_reasons,
        "output_checksum": stats.output_checksum,
        "warmup": a.warmup,
        "setup_s": setup_s,
        "run_s": run_s,
        "threads": bevy_tasks::ComputeTaskPool::get().thread_num(),
    }))
}

/// The decode stage's phases over the timed frames (ms a frame), and for AnimNet the forward
/// pass's GFLOP/s beside burn's best on one large convolution, measured here and now.
fn decode_phases(
    app: &bevy_app::App,
    crowd: &crate::crowd::CrowdEntities,
    deform: DeformKind,
    a: &BenchArgs,
) -> Result<Value> {
    let deformer = &app.world().resource::<crate::deform::ActiveDeformer>().0;
    let mut out = serde_json::Map::new();
    let mut forward_s = None;
    for (name, per_frame) in deformer.phases() {
        let timed = &per_frame[per_frame.len().saturating_sub(a.frames)..];
        let mean = timed.iter().sum::<f64>() / timed.len().max(1) as f64;
        if name == "forward" {
            forward_s = Some(mean);
        }
        out.insert(format!("{name}_ms"), json!(mean * 1e3));
    }
    if let (DeformKind::Neural, Some(forward_s)) = (deform, forward_s) {
        let flex = burn::tensor::Device::flex();
        let model = deepcloth_nets::animnet_model::AnimModel::load(&a.anim_model[0], &flex)?;
        let w = app.world();
        let batch = crowd
            .characters
            .iter()
            .flat_map(|(_, gs)| gs.iter())
            .filter(|&&g| {
                w.get::<crate::GarmentModel>(g)
                    .is_some_and(|m| m.0.mapping == deepcloth::garment::GarmentMapping::Body)
            })
            .count();
        let achieved = model.run.net.flops() * batch as f64 / forward_s.max(1e-12) / 1e9;
        out.insert("batch".into(), json!(batch));
        out.insert("shards".into(), json!(a.neural().shards()));
        out.insert(
            "forward".into(),
            json!(if a.anim_burn { "burn" } else { "cpu_kernels" }),
        );
        out.insert("smooth".into(), json!(a.anim_smooth.to_string()));
        out.insert("forward_gflops_per_s".into(), json!(achieved));
        out.insert(
            "conv_reference_gflops_per_s".into(),
            json!(deepcloth_nets::animnet_model::conv_reference_gflops(&flex)),
        );
    }
    Ok(Value::Object(out))
}

fn parse_list<T: std::str::FromStr>(s: &str, what: &str) -> Result<Vec<T>> {
    s.split(',')
        .map(str::trim)
        .filter(|x| !x.is_empty())
        .map(|x| {
            x.parse()
                .map_err(|_| Error::InvalidArgument(format!("--{what}: cannot read `{x}`")))
        })
        .collect()
}

/// Runs `bench`.
pub fn run(a: BenchArgs) -> Result<()> {
    let sizes: Vec<usize> = parse_list(&a.characters, "characters")?;
    let deforms: Vec<DeformKind> = parse_list(&a.deform, "deform")?;
    if sizes.is_empty() || sizes.contains(&0) || deforms.is_empty() || a.frames == 0 {
        return Err(Error::InvalidArgument(
            "bench needs --characters ≥ 1, a --deform and --frames ≥ 1".into(),
        ));
    }
    let mut lines = Vec::new();
    if sizes.len() == 1 && deforms.len() == 1 {
        lines.push(one(sizes[0], deforms[0], &a)?);
        say!("{}", lines[0]);
    } else {
        let exe = std::env::current_exe().map_err(|e| Error::io("current executable", e))?;
        for &d in &deforms {
            for &n in &sizes {
                if d == DeformKind::Sim && n > a.sim_up_to {
                    continue;
                }
                let d_name = d.name();
                let out = std::process::Command::new(&exe)
                    .args(a.child_args(n, d))
                    .output()
                    .map_err(|e| Error::io(&exe, e))?;
                if !out.status.success() {
                    return Err(Error::InvalidArgument(format!(
                        "bench of {n} characters ({d_name}) failed: {}",
                        String::from_utf8_lossy(&out.stderr)
                    )));
                }
                let text = String::from_utf8_lossy(&out.stdout);
                let line = text.lines().last().unwrap_or_default();
                let v: Value = serde_json::from_str(line).map_err(|e| {
                    Error::InvalidArgument(format!("bench child printed `{line}`: {e}"))
                })?;
                say!("{v}");
                lines.push(v);
            }
        }
    }
    if !a.json {
        for v in &lines {
            eprintln!(
                "{} characters, {} garments, {}: {:.0} garment-frames/s, {:.1} µs a garment-frame, peak {:.0} MB",
                v["characters"],
                v["garments"],
                v["deform"],
                v["garment_frames_per_s"].as_f64().unwrap_or(0.0),
                v["us_per_garment_frame"].as_f64().unwrap_or(0.0),
                v["peak_rss_mb"].as_f64().unwrap_or(0.0)
            );
        }
    }
    if let Some(path) = &a.plot {
        let series = deforms
            .iter()
            .map(|d| {
                let pts = lines
                    .iter()
                    .filter(|v| v["deform"] == json!(d))
                    .map(|v| {
                        (
                            v["characters"].as_f64().unwrap_or(1.0),
                            v["garment_frames_per_s"].as_f64().unwrap_or(0.0),
                        )
                    })
                    .collect::<Vec<_>>();
                (*d, pts)
            })
            .collect::<Vec<_>>();
        crate::cli::plot::scaling_plot(path, &series, 500.0)?;
        if !a.json {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn bench_args(argv: &[&str]) -> BenchArgs {
        match crate::cli::Cli::try_parse_from(argv).unwrap().command {
            Some(crate::cli::Command::Bench(a)) => a,
            _ => panic!("not a bench command: {argv:?}"),
        }
    }

    #[test]
    fn a_child_bench_gets_every_setting_of_its_parent() {
        let parent = bench_args(&[
            "deepcloth",
            "bench",
            "--characters",
            "1,16",
            "--deform",
            "skin,neural",
            "--frames",
            "7",
            "--warmup",
            "2",
            "--res",
            "64",
            "--seed",
            "5",
            "--clips",
            "01_03,a/b.bvh",
            "--anim-model",
            "m1,m2",
            "--anim-shards",
            "3",
            "--anim-smooth",
            "0.5",
            "--anim-burn",
        ]);
        let mut argv = vec!["deepcloth".to_string()];
        argv.extend(parent.child_args(16, DeformKind::Neural));
        let child = bench_args(&argv.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(
            (child.characters.as_str(), child.deform.as_str()),
            ("16", "neural")
        );
        assert!(child.json);
        assert_eq!(
            (child.frames, child.warmup, child.res, child.seed),
            (parent.frames, parent.warmup, parent.res, parent.seed)
        );
        assert_eq!(child.clips, parent.clips);
        assert_eq!(child.anim_model, parent.anim_model);
        assert_eq!(child.anim_shards, parent.anim_shards);
        assert_eq!(
            child.anim_smooth.to_string(),
            parent.anim_smooth.to_string()
        );
        assert_eq!(child.anim_burn, parent.anim_burn);
    }
}
