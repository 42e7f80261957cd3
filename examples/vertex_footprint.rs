//! How unevenly a garment's vertices read its AnimNet map: per garment, the texels of its loss region, its vertices, and the spread of the vertices' bilinear footprint over those texels (what `train animnet --vertex-weights` weighs the loss by).
//!
//! `cargo run --release --example vertex_footprint -- [--garments real,style/upper_train_0001]
//! [--res 64]` prints a line a garment (skirts on their cylinder): vertices, region texels, the footprint's mean and
//! coefficient of variation over the region, the share of region texels no vertex reads (weight
//! under 0.05), and its 10th and 90th percentiles.

use clap::Parser;
use deepcloth::body::{BodyModel, MacroParams};
use deepcloth::dataset::GarmentMaps;
use deepcloth::garment::{BodySurface, prepare};
use deepcloth::uv::MapResolution;

#[derive(Parser)]
struct Args {
    /// Garments (`deepcloth garments`), comma-separated.
    #[arg(
        long,
        default_value = "real,style/upper_train_0001,style/lower_train_0002,style/jumpsuit_train_0003"
    )]
    garments: String,
    /// Map resolution, texels a side.
    #[arg(long, default_value_t = 64)]
    res: usize,
}

fn main() -> deepcloth::Result<()> {
    let args = Args::parse();
    let model = BodyModel::load_default()?;
    let body = model.shape(&MacroParams::default())?;
    let surface = BodySurface::new(&model, &body);
    let res = MapResolution::from_texels(args.res)?;
    println!("garment vertices region_texels mean cv unread p10 p90");
    for g in prepare(&args.garments, &model, &body, &surface)? {
        let maps = GarmentMaps::new(&g, &surface, res);
        let layout = maps.layout();
        let region = layout.region();
        let footprint = layout.vertex_footprint(&g);
        let mut inside: Vec<f32> = (0..region.len())
            .filter(|&t| region[t] > 0.0)
            .map(|t| footprint[t])
            .collect();
        inside.sort_by(f32::total_cmp);
        let n = inside.len().max(1) as f32;
        let mean = inside.iter().sum::<f32>() / n;
        let sd = (inside.iter().map(|w| (w - mean).powi(2)).sum::<f32>() / n).sqrt();
        let unread = inside.iter().filter(|&&w| w < 0.05).count() as f32 / n;
        let at = |q: f32| inside[((inside.len() as f32 * q) as usize).min(inside.len() - 1)];
        println!(
            "{} {} {} {mean:.2} {:.2} {unread:.2} {:.2} {:.2}",
            g.garment.name,
            g.rest.len(),
            inside.len(),
            sd / mean,
            at(0.1),
            at(0.9)
        );
    }
    Ok(())
}
