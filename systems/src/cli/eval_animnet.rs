//! `deepcloth eval animnet`: AnimNet against the simulation on a dataset's sequences, beside
//! the garment skinned through its binding and the map's own ceiling; one JSON line a garment
//! kind and motion, then one a kind over every motion.

use clap::Args;
use deepcloth::Result;
use deepcloth::dataset::AnimDataset;
use deepcloth::uv::{MapResolution, MaskEncoding};
use deepcloth_nets::animnet_eval::{SequenceFigures, evaluate_sequence};
use deepcloth_nets::animnet_model::AnimModel;
use deepcloth_nets::pointnet_train::PointModel;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `eval animnet`.
#[derive(Debug, Args)]
pub struct EvalAnimNetArgs {
    /// The dataset folders, comma-separated (their sequences are pooled).
    #[arg(long, value_delimiter = ',', required = true)]
    pub data: Vec<PathBuf>,
    /// Split: test, val, train, or all (every sequence, e.g. of motions never seen).
    #[arg(long, default_value = "test")]
    pub split: String,
    /// The model folder (run.json, model.bpk); several, comma-separated, make an ensemble
    /// whose shift map is the mean of theirs (they must read the same inputs).
    #[arg(long, value_delimiter = ',', required = true)]
    pub model: Vec<PathBuf>,
    /// The PointNet baseline's model folder (`train pointnet`): its mean error is reported
    /// beside AnimNet's on the same sequences.
    #[arg(long)]
    pub pointnet: Option<PathBuf>,
    /// Backend: flex or wgpu.
    #[arg(long, default_value = "flex")]
    pub device: String,
    /// At most this many sequences (spread over the split), for a quick look.
    #[arg(long)]
    pub max_sequences: Option<usize>,
    /// Smooth AnimNet's residual over each sequence's frames, as `crowd --anim-smooth` does:
    /// the share of the last frame's residual kept (0: none), one for every kind or `kind=K`
    /// pairs over the runtime's default.
    #[arg(long, default_value = "0", value_parser = crate::cli::common::smoothing)]
    pub anim_smooth: deepcloth_nets::residual_smoothing::ResidualSmoothing,
    /// Print JSON lines (the default output; kept for symmetry with other commands).
    #[arg(long)]
    pub json: bool,
    /// Also write the mean errors by frame of the sequence, one JSON line a kind and frame
    /// (`kind`, `frame`, `vertices`, `animnet_mean_mm`, `skinned_mean_mm`), to this file.
    #[arg(long)]
    pub per_frame: Option<PathBuf>,
    /// Also write each sequence's own figures, one JSON line a sequence (the keys of the
    /// pooled lines, with `data`, `index`, `garment`, the window as `motion`, and
    /// `vertex_frames`, the weight it pools with), to this file: which sequences a pooled
    /// figure owes most to.
    #[arg(long)]
    pub per_sequence: Option<PathBuf>,
}

/// The motion a sequence's manifest name stands for: its clip without the window's start.
fn motion_of(name: &str) -> &str {
    name.split('@').next().unwrap_or(name)
}

/// Runs `eval animnet`.
pub fn run(a: EvalAnimNetArgs) -> Result<()> {
    let split = deepcloth::dataset::Split::parse_or_all(&a.split)?;
    let device = crate::cli::train::device(&a.device)?;
    let model =
        AnimModel::load_ensemble(&a.model, &device)?.with_shards(rayon::current_num_threads());
    let pointnet = match &a.pointnet {
        Some(dir) => Some(PointModel::load(dir, &device)?),
        None => None,
    };
    let res = MapResolution::from_texels(model.run.net.res)?;
    let encoding = MaskEncoding::parse(&model.run.data.encoding, model.run.data.tau)?;
    let (body_model, _) = crate::cli::common::shaped_body("")?;
    let mut sets = Vec::with_capacity(a.data.len());
    for dir in &a.data {
        sets.push(model.run.net.body_inputs_of(AnimDataset::open(
            dir,
            &body_model,
            res,
            encoding,
        )?));
    }
    let kind = model.run.data.garment_kind()?;
    let seqs = crate::cli::common::evaluation_sequences(&mut sets, split, kind, a.max_sequences)?;
    if seqs.is_empty() {
        let dirs: Vec<String> = a.data.iter().map(|d| d.display().to_string()).collect();
        return Err(deepcloth::Error::InvalidArgument(format!(
            "{}: no {} sequence of a kind the model knows",
            dirs.join(", "),
            a.split
        )));
    }
    let bar = indicatif::ProgressBar::new(seqs.len() as u64);
    let mut groups: BTreeMap<(String, String), (usize, SequenceFigures)> = BTreeMap::new();
    let mut per_sequence = String::new();
    for &(d, i) in &seqs {
        let data = &mut sets[d];
        let rec = data.manifest.sequences[i].clone();
        let garment_kind = data.manifest.garments[rec.garment].kind;
        let kind = garment_kind.name().to_string();
        let seq = data.read(i)?;
        let keep = a.anim_smooth.share(garment_kind);
        let fig = evaluate_sequence(&model, pointnet.as_ref(), data, &seq, keep)?;
        if a.per_sequence.is_some() {
            let mut line = fig.summary();
            line["data"] = a.data[d].display().to_string().into();
            line["index"] = rec.index.into();
            line["garment"] = data.manifest.garments[rec.garment].name.clone().into();
            line["kind"] = kind.clone().into();
            line["motion"] = rec.motion.clone().into();
            line["vertex_frames"] = fig.errors.len().into();
            per_sequence += &format!("{line}\n");
        }
        for key in [
            (kind.clone(), motion_of(&rec.motion).to_string()),
            (kind, "all".to_string()),
        ] {
            let g = groups.entry(key).or_default();
            g.0 += 1;
            g.1.add(fig.clone());
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    for ((kind, motion), (n, fig)) in &groups {
        let mut line = fig.summary();
        line["kind"] = kind.clone().into();
        line["motion"] = motion.clone().into();
        line["sequences"] = (*n).into();
        say!("{line}");
    }
    if let Some(path) = &a.per_frame {
        let mut text = String::new();
        for ((kind, _), (_, fig)) in groups.iter().filter(|((_, m), _)| m == "all") {
            for (frame, net, skin, n) in fig.by_frame() {
                let line = serde_json::json!({
                    "kind": kind, "frame": frame, "vertices": n,
                    "animnet_mean_mm": net, "skinned_mean_mm": skin,
                });
                text += &format!("{line}\n");
            }
        }
        deepcloth::io::write_atomic(path, text.as_bytes())?;
    }
    if let Some(path) = &a.per_sequence {
        deepcloth::io::write_atomic(path, per_sequence.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn motions_drop_the_window_start() {
        assert_eq!(super::motion_of("002_03@418"), "002_03");
        assert_eq!(super::motion_of("random:7"), "random:7");
    }
}
