//! Where a dataset sequence's simulated garment strays from its skinned self: by frame, how far and how much of it; at the worst frame, which body part the stray vertices are bound to and which they now lie nearest (a trouser leg caught on the other leg, a hem on the other foot).
//!
//! `cargo run --release --example stray_cloth -- --data runs/anim_am --sequence 126 [--stray-mm 150]`

use clap::Parser;
use deepcloth::body::{BodyModel, MeshId};
use deepcloth::dataset::AnimDataset;
use deepcloth::sim::MeshCollider;
use deepcloth::uv::{MapResolution, MaskEncoding};
use std::collections::BTreeMap;

#[derive(Parser)]
struct Args {
    /// The dataset folder.
    #[arg(long)]
    data: std::path::PathBuf,
    /// The sequence's index in the manifest.
    #[arg(long)]
    sequence: usize,
    /// A vertex further than this from its skinned position strays, mm.
    #[arg(long, default_value_t = 150.0)]
    stray_mm: f32,
}

fn main() -> deepcloth::Result<()> {
    let args = Args::parse();
    let model = BodyModel::load_default()?;
    let mut data = AnimDataset::open(
        &args.data,
        &model,
        MapResolution::R64,
        MaskEncoding::default(),
    )?;
    let seq = data.read(args.sequence)?;
    let garment = data.garment(seq.garment, &seq.shape)?.clone();
    let names = data.bodies[garment.body].1.skeleton.names.clone();
    println!(
        "{} on {}: {} vertices",
        data.manifest.garments[seq.garment].name,
        data.manifest.sequences[args.sequence].motion,
        garment.prep.rest.len()
    );
    let stray = args.stray_mm * 1e-3;
    let mut worst = (0, 0usize);
    for f in 0..seq.poses.len() {
        let frame = data.render_frame(&seq, f)?;
        let mut d: Vec<f32> = frame
            .skinned
            .iter()
            .zip(&seq.offsets[f])
            .map(|(a, b)| a.distance(*b))
            .collect();
        let count = d.iter().filter(|&&x| x > stray).count();
        if count > worst.1 {
            worst = (f, count);
        }
        d.sort_by(f32::total_cmp);
        let n = d.len();
        println!(
            "frame {f:2}: median {:.0} mm, p95 {:.0}, max {:.0}; {count} vertices ({:.1} %) further than {} mm",
            d[n / 2] * 1e3,
            d[n * 95 / 100] * 1e3,
            d[n - 1] * 1e3,
            100.0 * count as f32 / n as f32,
            args.stray_mm
        );
    }
    let f = worst.0;
    let frame = data.render_frame(&seq, f)?;
    let world = garment
        .maps
        .layout()
        .world(&model, &frame.posed, &garment.prep, &seq.offsets[f]);
    let tris = &model.mesh(MeshId::Body).triangles;
    let body = MeshCollider::new(frame.posed.mesh_positions(&model, MeshId::Body), tris);
    let bones = model.triangle_bones(MeshId::Body);
    let mut tally: BTreeMap<(&str, &str), (usize, f32)> = BTreeMap::new();
    for (v, (a, b)) in frame.skinned.iter().zip(&seq.offsets[f]).enumerate() {
        if a.distance(*b) <= stray {
            continue;
        }
        let bound = &names[bones[garment.prep.correspondences[v].triangle as usize] as usize];
        let (dist, _, _, t) = body.signed_distance_near(world[v], None);
        let near = &names[bones[t as usize] as usize];
        let e = tally.entry((bound, near)).or_default();
        e.0 += 1;
        e.1 += dist;
    }
    println!("frame {f}, the stray vertices:");
    for ((bound, near), (count, dist)) in tally {
        println!(
            "  bound to {bound}, nearest {near}: {count} vertices, {:.0} mm from it",
            dist / count as f32 * 1e3
        );
    }
    Ok(())
}
