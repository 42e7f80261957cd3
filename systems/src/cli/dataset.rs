//! `deepcloth dataset`: the training-data generator, with a progress bar.

use clap::Args;
use deepcloth::Result;
use deepcloth::body::BodyModel;
use deepcloth::dataset::{ClipSource, Sampling};
use deepcloth::dataset::{
    DatasetRecipe, GenerateLimits, MotionSource, Split, clip_windows, generate_within,
};
use std::path::PathBuf;

/// Arguments of `dataset`.
#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// Output folder (an interrupted run in it resumes).
    #[arg(long)]
    pub out: PathBuf,
    /// Garments: names, outfits, `real`, `procedural`, `procedural:N`, `styles:[KIND:]N`,
    /// `test-styles:[KIND:]N`, `all`, comma-separated.
    #[arg(long, default_value = "procedural:2")]
    pub garments: String,
    /// Clips in assets/poses without extension, paths, or folders of .bvh files,
    /// comma-separated.
    #[arg(long, default_value = "01_01")]
    pub clips: String,
    /// The sampled recipe: this many training and validation sequences, each one seeded draw of
    /// (garment unit, body shape, motion window from `--clips` or random poses), instead of
    /// every garment on every motion and shape.
    #[arg(long)]
    pub sample: Option<usize>,
    /// With `--sample`: test sequences, drawn from `--test-clips` only.
    #[arg(long, default_value_t = 0)]
    pub test_sample: usize,
    /// With `--sample`: whole clips kept for the test split (names, paths or folders),
    /// refused when one has a training clip's content.
    #[arg(long, default_value = "")]
    pub test_clips: String,
    /// With `--sample`: share of training sequences on random poses.
    #[arg(long, default_value_t = 0.15)]
    pub random_share: f32,
    /// With `--sample`: share of training clip windows played mirrored left to right (drawn
    /// apart from the rest of the plan, so the same seed keeps the same garments, shapes and
    /// windows; test windows are never mirrored).
    #[arg(long, default_value_t = 0.0)]
    pub mirror_share: f32,
    /// With `--sample`: the tempo training clip windows are played at, `SLOWEST,FASTEST`
    /// (drawn log-uniformly apart from the rest of the plan) or one value; test windows are
    /// played as recorded.
    #[arg(long, default_value = "1")]
    pub tempo: String,
    /// Windows of `--frames` frames taken from each clip, spread evenly over it (1: its start).
    #[arg(long, default_value_t = 1)]
    pub windows: usize,
    /// Random pose sequences added to the clips.
    #[arg(long, default_value_t = 0)]
    pub random_poses: usize,
    /// Output frames a sequence (30 fps).
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Map resolution the dataset is meant for (maps are rasterized from it at any R).
    #[arg(long, default_value_t = 128)]
    pub res: usize,
    /// Body shapes (the default one, then seeded random ones).
    #[arg(long, default_value_t = 1)]
    pub shapes: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulate with the side-keeping contact: cloth a limb passes, or a constraint pulls
    /// most of the way through one, goes back out on the side it came from (off by default:
    /// the closest-point push every shipped model's data was made with).
    #[arg(long)]
    pub keep_contact_sides: bool,
    /// Output frames simulated before each sequence's first stored frame and not stored: the
    /// clip's own motion before the window (the window's first pose held where the clip has
    /// too little before it, and for random poses), so that the cloth at frame 0 carries the
    /// motion that led to it, not the settle's blend out of the rest pose. The stored frames
    /// are the same window's either way.
    #[arg(long, default_value_t = 0)]
    pub lead_in: usize,
    /// Start no new simulation after this many minutes: the manifest lists what is done, and
    /// the same command goes on from there.
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Simulate only the sequences of these splits (`train`, `val`, `test`, comma-separated;
    /// `all` by default), leaving the others pending: the plan is the whole recipe's, so the
    /// same command without `--splits` later makes the rest.
    #[arg(long, default_value = "all")]
    pub splits: String,
}

/// The command a manifest records: the binary as `deepcloth` and without `--minutes` and
/// `--splits`, which say how a folder is made in parts, not what is in it, so that one recipe
/// run from anywhere, in any parts, makes one manifest.
fn recipe_command(args: impl IntoIterator<Item = String>) -> String {
    let mut args = args.into_iter().skip(1);
    let mut kept = vec!["deepcloth".to_string()];
    while let Some(a) = args.next() {
        match a.split_once('=').map_or(a.as_str(), |(flag, _)| flag) {
            "--minutes" | "--splits" => {
                if !a.contains('=') {
                    args.next();
                }
            }
            _ => kept.push(a),
        }
    }
    kept.join(" ")
}

/// The splits a `--splits` list names; `None` for every split.
fn parse_splits(list: &str) -> Result<Option<Vec<Split>>> {
    let mut out = Vec::new();
    for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match Split::parse_or_all(name)? {
            None => return Ok(None),
            Some(s) => out.push(s),
        }
    }
    if out.is_empty() {
        return Err(deepcloth::Error::InvalidArgument(
            "--splits names no split: use train, val, test or all".into(),
        ));
    }
    Ok(Some(out))
}

/// The .bvh files a comma-separated list names: clip names in assets/poses, paths, and folders
/// (their .bvh files, sorted).
fn clip_files(list: &str) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for c in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let p = PathBuf::from(c);
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(&p)
                .map_err(|e| deepcloth::Error::io(&p, e))?
                .flatten()
                .map(|e| e.path())
                .filter(|f| f.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")))
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(deepcloth::Error::InvalidArgument(format!(
                    "{}: no .bvh file in the folder",
                    p.display()
                )));
            }
            out.extend(found);
        } else {
            out.push(deepcloth::assets::clip_path(c));
        }
    }
    Ok(out)
}

/// `--tempo`: `SLOWEST,FASTEST` or one value for both.
fn parse_tempo(text: &str) -> Result<(f32, f32)> {
    let bad = || {
        deepcloth::Error::InvalidArgument(format!(
            "--tempo {text}: want SLOWEST,FASTEST or one number, e.g. 0.7,1.5"
        ))
    };
    let values = text
        .split(',')
        .map(|v| v.trim().parse::<f32>().map_err(|_| bad()))
        .collect::<Result<Vec<f32>>>()?;
    match values[..] {
        [t] => Ok((t, t)),
        [a, b] => Ok((a, b)),
        _ => Err(bad()),
    }
}

/// Runs `dataset`.
pub fn run(a: DatasetArgs) -> Result<()> {
    if a.frames == 0 {
        return Err(deepcloth::Error::InvalidArgument(
            "--frames must be at least 1".into(),
        ));
    }
    deepcloth::uv::MapResolution::from_texels(a.res)?;
    let splits = parse_splits(&a.splits)?;
    let model = BodyModel::load_default()?;
    let sampling = match a.sample {
        Some(samples) => {
            let read = |list: &str| -> Result<Vec<ClipSource>> {
                clip_files(list)?
                    .iter()
                    .map(|p| ClipSource::read(p))
                    .collect()
            };
            let test_clips = read(&a.test_clips)?;
            // A folder of clips may hold the test clips too: those leave training.
            let (kept_out, train_clips): (Vec<ClipSource>, Vec<ClipSource>) = read(&a.clips)?
                .into_iter()
                .partition(|c| test_clips.iter().any(|t| t.sha256 == c.sha256));
            for c in &kept_out {
                say!("{}: a test clip, kept out of training", c.path.display());
            }
            Some(Sampling {
                samples,
                test_samples: a.test_sample,
                train_clips,
                test_clips,
                random_share: a.random_share,
                mirror_share: a.mirror_share,
                tempo: parse_tempo(&a.tempo)?,
            })
        }
        None => None,
    };
    let mut motions: Vec<MotionSource> = Vec::new();
    let grid_clips = if sampling.is_some() {
        Vec::new()
    } else {
        clip_files(&a.clips)?
    };
    for path in grid_clips {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let starts = if a.windows > 1 {
            let bvh = deepcloth::motion::Bvh::read(&path)?;
            clip_windows(bvh.frames(), bvh.frame_time, a.frames, a.windows)
        } else {
            vec![1]
        };
        for start in starts {
            motions.push(MotionSource::Clip {
                name: name.clone(),
                path: path.clone(),
                start,
                mirrored: false,
                tempo: 1.0,
            });
        }
    }
    motions.extend((0..a.random_poses).map(MotionSource::Random));
    let command = recipe_command(std::env::args());
    let recipe = DatasetRecipe {
        garments: a.garments.clone(),
        motions,
        frames: a.frames,
        shapes: a.shapes,
        seed: a.seed,
        command,
        sampling,
        keep_contact_sides: a.keep_contact_sides,
        lead_in_frames: a.lead_in,
    };
    let bar = indicatif::ProgressBar::new(1);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} sequences {msg} [{elapsed}, eta {eta}]",
        )
        .expect("static template"),
    );
    if a.minutes.is_some_and(|m| !(m > 0.0 && m.is_finite())) {
        return Err(deepcloth::Error::InvalidArgument(
            "--minutes must be positive".into(),
        ));
    }
    let limits = GenerateLimits {
        deadline: a
            .minutes
            .map(|m| std::time::Instant::now() + std::time::Duration::from_secs_f64(m * 60.0)),
        splits,
    };
    let (manifest, stats) = generate_within(
        &recipe,
        &model,
        &a.out,
        &mut |done, total, msg| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            bar.set_message(msg.to_string());
        },
        &limits,
    )?;
    bar.finish_and_clear();
    say!(
        "wrote {} ({} garments, {} sequences: {} simulated ({} of them again, their garment changed), {} resumed, {} skipped, {} pending)",
        a.out.join("manifest.json").display(),
        manifest.garments.len(),
        manifest.sequences.len(),
        stats.simulated,
        stats.stale,
        stats.reused,
        stats.skipped,
        stats.pending
    );
    if stats.pending > 0 {
        say!(
            "{} sequences pending (--minutes passed, or --splits left their split out): run the command again, without --splits, to make them",
            stats.pending
        );
    }
    let worst = |f: fn(&deepcloth::dataset::SequenceRecord) -> Option<f32>| {
        manifest
            .sequences
            .iter()
            .filter_map(f)
            .fold(0.0f32, f32::max)
            * 100.0
    };
    let written: Vec<_> = manifest
        .sequences
        .iter()
        .filter(|s| s.file.is_some())
        .collect();
    let over = |f: fn(&deepcloth::dataset::SequenceRecord) -> Option<f32>, limit: f32| {
        written
            .iter()
            .filter(|s| f(s).is_some_and(|x| x >= limit))
            .count()
    };
    say!(
        "checks over {} sequences: worst penetration {:.2} % ({} at 1 % or more), worst garment-garment penetration {:.2} % ({}), worst mean stretch {:.2} % ({} at 3 % or more; per-edge mean: worst {:.2} %, {} at 3 % or more)",
        written.len(),
        worst(|s| s.penetration),
        over(|s| s.penetration, 0.01),
        worst(|s| s.layer_penetration),
        over(|s| s.layer_penetration, 0.01),
        worst(|s| s.stretch),
        over(|s| s.stretch, 0.03),
        worst(|s| s.stretch_per_edge),
        over(|s| s.stretch_per_edge, 0.03),
    );
    let (within, both) = manifest.stretch_within_skinned();
    say!(
        "stretch no more than the garment skinned through its binding on the same frames (the skin under it): {within} of {both} sequences"
    );
    for split in deepcloth::dataset::Split::ALL {
        let by_kind: Vec<String> = manifest
            .skinned_baseline(split)
            .iter()
            .map(|b| {
                format!(
                    "{} {:.1} mm ({} sequences)",
                    b.kind,
                    b.mean_error * 1e3,
                    b.sequences
                )
            })
            .collect();
        if !by_kind.is_empty() {
            say!(
                "skinned-through-the-binding baseline, mean distance to the simulation, {split}: {}",
                by_kind.join(", ")
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_recorded_command_names_the_recipe_not_the_parts() {
        let argv = |s: &str| s.split(' ').map(String::from).collect::<Vec<_>>();
        let recorded = "deepcloth dataset --out runs/d --garments real --seed 4";
        for called in [
            "target/release/deepcloth dataset --out runs/d --garments real --seed 4",
            "runs/deepcloth.bin dataset --out runs/d --minutes 40 --garments real --seed 4",
            "./deepcloth dataset --out runs/d --garments real --splits test --seed 4 --minutes=5",
        ] {
            assert_eq!(recipe_command(argv(called)), recorded, "{called}");
        }
    }

    #[test]
    fn a_tempo_is_one_value_or_a_range() {
        assert_eq!(parse_tempo("1").unwrap(), (1.0, 1.0));
        assert_eq!(parse_tempo("0.7, 1.5").unwrap(), (0.7, 1.5));
        for bad in ["", "fast", "0.5,1,2"] {
            assert!(parse_tempo(bad).is_err(), "{bad}");
        }
    }
}
