//! Where a garment's strain comes from on one of the dataset's random pose sequences: elongation and compression by height band, simulated against skinned through its binding.
//!
//! `cargo run --release --example stretch_by_region -- --garment female_casualsuit01/lower
//! --random 0 [--friction F --stretch-compliance C --bend-stiffness B --thickness T]`

use clap::Parser;
use deepcloth::body::{BodyModel, MacroParams};
use deepcloth::dataset::random_pose_clip;
use deepcloth::garment::BodySurface;
use deepcloth::garment::prepare;
use deepcloth::sim::{DriveParams, simulate_clip};
use glam::Vec3;

#[derive(Parser)]
struct Args {
    /// Garment name (`deepcloth garments`).
    #[arg(long, default_value = "female_casualsuit01/lower")]
    garment: String,
    /// Which random pose sequence (`random:K` in a manifest).
    #[arg(long, default_value_t = 0)]
    random: usize,
    /// The recipe's seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output frames (30 fps).
    #[arg(long, default_value_t = 30)]
    frames: usize,
    /// Height bands, waist (or collar) down.
    #[arg(long, default_value_t = 6)]
    bands: usize,
    /// Friction instead of the default.
    #[arg(long)]
    friction: Option<f32>,
    /// Stretch compliance instead of the default.
    #[arg(long)]
    stretch_compliance: Option<f32>,
    /// Bending stiffness instead of the default.
    #[arg(long)]
    bend_stiffness: Option<f32>,
    /// Collision thickness (m) instead of the default.
    #[arg(long)]
    thickness: Option<f32>,
}

/// Length-weighted elongation Σ max(l − l0, 0) / Σ l0 and compression Σ max(l0 − l, 0) / Σ l0,
/// over all edges and per band.
struct Strain {
    elongation: f64,
    compression: f64,
    bands: Vec<(f64, f64)>,
}

fn strain(rest: &[Vec3], x: &[Vec3], edges: &[(u32, u32)], band_of: &[usize], n: usize) -> Strain {
    let (mut el, mut co, mut total) = (0f64, 0f64, 0f64);
    let (mut b_el, mut b_co, mut b_l) = (vec![0f64; n], vec![0f64; n], vec![0f64; n]);
    for (&(a, b), &k) in edges.iter().zip(band_of) {
        let l0 = rest[a as usize].distance(rest[b as usize]) as f64;
        let dl = x[a as usize].distance(x[b as usize]) as f64 - l0;
        total += l0;
        b_l[k] += l0;
        if dl > 0.0 {
            el += dl;
            b_el[k] += dl;
        } else {
            co -= dl;
            b_co[k] -= dl;
        }
    }
    Strain {
        elongation: el / total,
        compression: co / total,
        bands: (0..n)
            .map(|k| (b_el[k] / b_l[k].max(1e-12), b_co[k] / b_l[k].max(1e-12)))
            .collect(),
    }
}

fn main() -> deepcloth::Result<()> {
    let a = Args::parse();
    let model = BodyModel::load_default()?;
    let body = model.shape(&MacroParams::default())?;
    let surface = BodySurface::new(&model, &body);
    let prep = prepare(&a.garment, &model, &body, &surface)?
        .into_iter()
        .next()
        .ok_or_else(|| deepcloth::Error::InvalidArgument(format!("no garment {}", a.garment)))?;
    let clip = random_pose_clip(&body.skeleton, a.seed, a.random, a.frames);
    let mut params = DriveParams::default();
    params.cloth.friction = a.friction.unwrap_or(params.cloth.friction);
    params.stretch_compliance = a.stretch_compliance.unwrap_or(params.stretch_compliance);
    params.bend_stiffness = a.bend_stiffness.unwrap_or(params.bend_stiffness);
    params.cloth.thickness = a.thickness.unwrap_or(params.cloth.thickness);
    let frames = simulate_clip(&prep, &model, &body, &clip, a.frames, &params)?;

    let rest = &prep.rest;
    let edges = deepcloth::mesh::unique_edges(&prep.garment.triangles);
    let n = a.bands.max(1);
    let top = rest.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    let bottom = rest.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    let band_of: Vec<usize> = edges
        .iter()
        .map(|&(p, q)| {
            let y = 0.5 * (rest[p as usize].y + rest[q as usize].y);
            (((top - y) / (top - bottom).max(1e-6) * n as f32) as usize).min(n - 1)
        })
        .collect();

    let (mut sim_sum, mut skin_sum) = ((0f64, 0f64), (0f64, 0f64));
    let mut bands = vec![(0f64, 0f64, 0f64, 0f64); n];
    let mut measured = 0f64;
    for f in &frames {
        let s = strain(rest, &f.garment, &edges, &band_of, n);
        let skinned = prep.skinned(&body, &body.skeleton.forward(&f.pose));
        let k = strain(rest, &skinned, &edges, &band_of, n);
        sim_sum = (sim_sum.0 + s.elongation, sim_sum.1 + s.compression);
        skin_sum = (skin_sum.0 + k.elongation, skin_sum.1 + k.compression);
        for (b, (sb, kb)) in bands.iter_mut().zip(s.bands.iter().zip(&k.bands)) {
            *b = (b.0 + sb.0, b.1 + sb.1, b.2 + kb.0, b.3 + kb.1);
        }
        measured += f.measure.stretch as f64;
    }
    let m = 100.0 / frames.len().max(1) as f64;
    println!(
        "{} on random:{} ({} frames): simulated +{:.2} % -{:.2} % (the dataset's stretch {:.2} %), skinned +{:.2} % -{:.2} %",
        a.garment,
        a.random,
        frames.len(),
        sim_sum.0 * m,
        sim_sum.1 * m,
        measured * m,
        skin_sum.0 * m,
        skin_sum.1 * m
    );
    for (k, b) in bands.iter().enumerate() {
        println!(
            "  band {k} of {n} from the top: simulated +{:.2} % -{:.2} %, skinned +{:.2} % -{:.2} %",
            b.0 * m,
            b.1 * m,
            b.2 * m,
            b.3 * m
        );
    }
    Ok(())
}
