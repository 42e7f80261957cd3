//! How much of the cloth's residual over skinning rides with the body's rotation: the residual maps of a dataset split in the root frame and in the body's local frames, and how much of each a per-sequence (or per-garment) constant leaves.
//!
//! `cargo run --release --example residual_in_body_frames -- --data runs/anim_am [--split test]`
//! prints, a kind a line, the residual's mean length and what remains of it about its mean over
//! each sequence, root frame and local frames (`BodyUvRaster::render_frames`), texels of the
//! loss region at 64²; then the spread about their mean of the per-sequence means of one garment
//! on one body across the sequences it has (every split), in both frames. A residual that rides
//! with the limbs is nearer constant in the local frames.

use clap::Parser;
use deepcloth::body::BodyModel;
use deepcloth::dataset::{AnimDataset, Split};
use deepcloth::garment::GarmentKind;
use deepcloth::uv::{BodyUvRaster, MapResolution, MaskEncoding, rotate_by_frames};
use glam::Vec3;
use std::collections::BTreeMap;

#[derive(Parser)]
struct Args {
    /// The dataset folder.
    #[arg(long)]
    data: std::path::PathBuf,
    /// The split of the per-sequence figures: train, val or test.
    #[arg(long, default_value = "test")]
    split: String,
}

/// Residual maps `[3, R, R]` in the root frame and the local ones: a sequence's, a frame each,
/// or a garment's, a sequence's mean each.
struct Residuals {
    root: Vec<Vec<f32>>,
    local: Vec<Vec<f32>>,
    region: Vec<f32>,
}

fn texel(m: &[f32], n: usize, t: usize) -> Vec3 {
    Vec3::new(m[t], m[n + t], m[2 * n + t])
}

fn mean_map(maps: &[Vec<f32>]) -> Vec<f32> {
    let mut out = vec![0.0; maps[0].len()];
    for m in maps {
        for (o, v) in out.iter_mut().zip(m) {
            *o += v / maps.len() as f32;
        }
    }
    out
}

/// Σ over region texels and maps of |map − mean|, and the count.
fn spread(maps: &[Vec<f32>], region: &[f32]) -> (f64, f64) {
    let (n, mean) = (region.len(), mean_map(maps));
    let (mut sum, mut count) = (0f64, 0f64);
    for t in (0..n).filter(|&t| region[t] > 0.0) {
        for m in maps {
            sum += (texel(m, n, t) - texel(&mean, n, t)).length() as f64;
            count += 1.0;
        }
    }
    (sum, count)
}

fn main() -> deepcloth::Result<()> {
    let args = Args::parse();
    let split = match args.split.as_str() {
        "train" => Split::Train,
        "val" => Split::Val,
        _ => Split::Test,
    };
    let model = BodyModel::load_default()?;
    let res = MapResolution::R64;
    let mut data = AnimDataset::open(&args.data, &model, res, MaskEncoding::default())?;
    let raster = BodyUvRaster::new(&model, res);
    let mm = deepcloth::dataset::SHIFT_SCALE_M as f64 * 1e3;
    // kind -> [Σ|r|, Σ root spread, Σ local spread, count]
    let mut per_kind: BTreeMap<String, [f64; 4]> = BTreeMap::new();
    // (garment, shape) -> its sequences' mean maps
    let mut per_garment: BTreeMap<(usize, String), Residuals> = BTreeMap::new();
    for i in data.sequences(None, None) {
        let seq = data.read(i)?;
        if data.kind(seq.garment) == Some(GarmentKind::Skirt) {
            continue;
        }
        let garment = data.garment(seq.garment, &seq.shape)?.clone();
        let body = data.bodies[garment.body].1.clone();
        let mut r = Residuals {
            root: Vec::new(),
            local: Vec::new(),
            region: garment.region.clone(),
        };
        for f in 0..seq.poses.len() {
            let frame = data.render_frame(&seq, f)?;
            let s = &frame.sample;
            let root: Vec<f32> = s
                .target
                .iter()
                .zip(&s.skinned)
                .map(|(a, b)| a - b)
                .collect();
            let mut local = root.clone();
            rotate_by_frames(
                &mut local,
                &raster.render_frames(&model, &body, &frame.posed),
                true,
            );
            r.root.push(root);
            r.local.push(local);
        }
        let entry = per_garment
            .entry((seq.garment, format!("{:?}", seq.shape)))
            .or_insert_with(|| Residuals {
                root: Vec::new(),
                local: Vec::new(),
                region: r.region.clone(),
            });
        entry.root.push(mean_map(&r.root));
        entry.local.push(mean_map(&r.local));
        if data.manifest.sequences[i].split != split {
            continue;
        }
        let kind = format!("{:?}", data.kind(seq.garment).expect("a listed garment"));
        let k = per_kind.entry(kind).or_default();
        let n = r.region.len();
        for t in (0..n).filter(|&t| r.region[t] > 0.0) {
            k[0] += r
                .root
                .iter()
                .map(|m| texel(m, n, t).length() as f64)
                .sum::<f64>();
        }
        let (root, count) = spread(&r.root, &r.region);
        let (local, _) = spread(&r.local, &r.region);
        k[1] += root;
        k[2] += local;
        k[3] += count;
    }
    println!("kind residual_mm about_sequence_mean_root_mm local_mm local_over_root");
    for (kind, [r, root, local, count]) in &per_kind {
        println!(
            "{kind} {:.2} {:.2} {:.2} {:.3}",
            r / count * mm,
            root / count * mm,
            local / count * mm,
            local / root
        );
    }
    let (mut root, mut local, mut count, mut groups) = (0f64, 0f64, 0f64, 0);
    for g in per_garment.values().filter(|g| g.root.len() > 1) {
        groups += 1;
        let (r, c) = spread(&g.root, &g.region);
        root += r;
        local += spread(&g.local, &g.region).0;
        count += c;
    }
    println!(
        "across sequences of one garment on one body ({groups} with two or more): root {:.2} mm, local {:.2} mm, local over root {:.3}",
        root / count * mm,
        local / count * mm,
        local / root
    );
    Ok(())
}
