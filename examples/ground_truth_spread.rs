//! How far simulations of the same stored frames lie apart when only what came before the window differs (dataset folders of one plan, e.g. with several `--lead-in`s): per kind, their mean distance, its profile over the frames, and the floor it puts under any network that reads only the window.
//!
//! `cargo run --release --example ground_truth_spread -- --data runs/anim_unseen,runs/anim_unseen_li15 [--split all]`
//!
//! AnimNet's inputs at a frame are the body's pose and motion in the window, identical in every
//! folder, so it predicts the same cloth P for all; per vertex |A − P| + |B − P| ≥ |A − B|, so
//! its mean error over two folders is at least half their mean distance, whatever it learnt.
//! With more folders it also prints the mean distance from each draw to the draws' own mean,
//! the error of the best single answer those draws know of. Sequences are paired by index and
//! must name the same garment, motion and shape in every folder.

use clap::Parser;
use deepcloth::body::BodyModel;
use deepcloth::dataset::{AnimDataset, Split, static_and_dynamic};
use deepcloth::garment::GarmentKind;
use deepcloth::uv::{MapResolution, MaskEncoding};
use glam::Vec3;
use std::collections::BTreeMap;

#[derive(Parser)]
struct Args {
    /// Dataset folders of one plan, comma-separated (at least two).
    #[arg(long, value_delimiter = ',', required = true)]
    data: Vec<std::path::PathBuf>,
    /// Sequences of this split only: train, val, test or all.
    #[arg(long, default_value = "all")]
    split: String,
}

/// Sums of one kind, a frame each: mean pairwise distance, mean distance to the draws' mean;
/// and, a sequence each, the pairwise distance split into what the sequence's frames share and
/// what changes (`static_and_dynamic`), per vertex-frame.
#[derive(Default)]
struct KindSums {
    pairwise: Vec<(f64, usize)>,
    split: (f64, f64),
    to_mean: Vec<f64>,
    skinned: Vec<f64>,
    sequences: usize,
}

fn main() -> deepcloth::Result<()> {
    let args = Args::parse();
    let model = BodyModel::load_default()?;
    let sets = args
        .data
        .iter()
        .map(|d| AnimDataset::open(d, &model, MapResolution::R64, MaskEncoding::default()))
        .collect::<deepcloth::Result<Vec<_>>>()?;
    if sets.len() < 2 {
        return Err(deepcloth::Error::InvalidArgument(
            "--data needs two folders or more".into(),
        ));
    }
    let split = Split::parse_or_all(&args.split)?;
    let first = &sets[0].manifest;
    let mut kinds: BTreeMap<GarmentKind, KindSums> = BTreeMap::new();
    for (i, r0) in first.sequences.iter().enumerate() {
        let records: Vec<_> = sets.iter().map(|s| s.manifest.sequences.get(i)).collect();
        if split.is_some_and(|s| s != r0.split)
            || records.iter().any(|r| r.is_none_or(|r| r.file.is_none()))
        {
            continue;
        }
        let name = &first.garments[r0.garment].name;
        for (set, r) in sets.iter().zip(&records) {
            let r = r.expect("checked above");
            if &set.manifest.garments[r.garment].name != name
                || r.motion != r0.motion
                || r.shape != r0.shape
            {
                return Err(deepcloth::Error::InvalidArgument(format!(
                    "sequence {i} is {name} on {} in {} but {} on {} in {}",
                    r0.motion,
                    args.data[0].display(),
                    set.manifest.garments[r.garment].name,
                    r.motion,
                    set.dir.display()
                )));
            }
        }
        let seqs = sets
            .iter()
            .map(|s| s.read(i))
            .collect::<deepcloth::Result<Vec<_>>>()?;
        let k = kinds.entry(first.garments[r0.garment].kind).or_default();
        k.sequences += 1;
        k.skinned.extend(records.iter().map(|r| {
            r.and_then(|r| r.skinned_error)
                .map_or(0.0, |e| e as f64 * 1e3)
        }));
        let frames = seqs.iter().map(|s| s.offsets.len()).min().unwrap_or(0);
        if k.pairwise.len() < frames {
            k.pairwise.resize(frames, (0.0, 0));
            k.to_mean.resize(frames, 0.0);
        }
        let pairs = (seqs.len() * (seqs.len() - 1) / 2) as f64;
        for a in 0..seqs.len() {
            for b in a + 1..seqs.len() {
                let diff: Vec<Vec<Vec3>> = (0..frames)
                    .map(|f| {
                        let (p, q) = (&seqs[a].offsets[f], &seqs[b].offsets[f]);
                        p.iter().zip(q).map(|(p, q)| *p - *q).collect()
                    })
                    .collect();
                let vertices = diff.first().map_or(0, Vec::len).max(1) as f64;
                for (f, d) in diff.iter().enumerate() {
                    let sum: f64 = d.iter().map(|v| v.length() as f64).sum();
                    k.pairwise[f].0 += 1e3 * sum / vertices / pairs;
                }
                let (fixed, moving) = static_and_dynamic(&diff);
                let n = frames.max(1) as f64 * vertices;
                k.split.0 += 1e3 * fixed / n / pairs;
                k.split.1 += 1e3 * moving / n / pairs;
            }
        }
        for f in 0..frames {
            k.pairwise[f].1 += 1;
            let draws: Vec<&[Vec3]> = seqs.iter().map(|s| s.offsets[f].as_slice()).collect();
            let mut to_mean = 0.0;
            for v in 0..draws[0].len() {
                let mean = draws.iter().map(|d| d[v]).sum::<Vec3>() / draws.len() as f32;
                to_mean += draws
                    .iter()
                    .map(|d| d[v].distance(mean) as f64)
                    .sum::<f64>()
                    / draws.len() as f64;
            }
            k.to_mean[f] += 1e3 * to_mean / draws[0].len().max(1) as f64;
        }
    }
    println!(
        "{} folders; a kind a line: sequences, mean pairwise distance mm (the floor under a window-only network is half of it), to the draws' mean, skinning's mean error, the pairwise distance split into what a sequence's frames share and what changes, and by frame",
        sets.len()
    );
    for (kind, k) in &kinds {
        let per_frame: Vec<f64> = k
            .pairwise
            .iter()
            .map(|(s, n)| s / (*n).max(1) as f64)
            .collect();
        let frames = per_frame.len().max(1) as f64;
        let pair = per_frame.iter().sum::<f64>() / frames;
        let to_mean = k.to_mean.iter().sum::<f64>() / (frames * k.sequences.max(1) as f64);
        let skinned = k.skinned.iter().sum::<f64>() / k.skinned.len().max(1) as f64;
        let profile: Vec<String> = [0, 1, 2, 5, 10, 15, 20, 29]
            .iter()
            .filter_map(|&f| per_frame.get(f).map(|d| format!("{f}:{d:.1}")))
            .collect();
        println!(
            "{kind:?}, {}: pairwise {pair:.2} (floor {:.2}, {:.3} of skinning); to the mean {to_mean:.2} ({:.3}); skinned {skinned:.2}; static {:.2}, dynamic {:.2}; by frame {}",
            k.sequences,
            pair / 2.0,
            pair / 2.0 / skinned,
            to_mean / skinned,
            k.split.0 / k.sequences.max(1) as f64,
            k.split.1 / k.sequences.max(1) as f64,
            profile.join(" ")
        );
    }
    Ok(())
}
