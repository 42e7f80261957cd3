//! `deepcloth normal-map`: the root-frame body normal map of a BVH frame as PNG.

use crate::cli::common::BodyFrameArgs;
use clap::Args;
use deepcloth::Result;
use deepcloth::io::write_png_rgb;
use deepcloth::uv::{BodyUvRaster, MapResolution, normal_map_rgb};
use glam::Vec3;
use std::path::PathBuf;

/// Arguments of `normal-map`.
#[derive(Debug, Args)]
pub struct NormalMapArgs {
    #[command(flatten)]
    pub body: BodyFrameArgs,
    /// Resolution: 64, 128 or 256.
    #[arg(long, default_value_t = 128)]
    pub res: usize,
    /// Output PNG.
    #[arg(long, default_value = "nm.png")]
    pub out: PathBuf,
    /// Also write the position map, coloured by the body's bounding box.
    #[arg(long)]
    pub positions: Option<PathBuf>,
}

/// Runs `normal-map`.
pub fn run(a: NormalMapArgs) -> Result<()> {
    let res = MapResolution::from_texels(a.res)?;
    let (model, _, posed) = a.body.posed(false)?;
    let raster = BodyUvRaster::new(&model, res);
    let maps = raster.render_new(&model, &posed);
    let r = res.texels() as u32;
    write_png_rgb(&a.out, r, r, &normal_map_rgb(&maps))?;
    say!(
        "wrote {} ({r}x{r}, {} texels on the body)",
        a.out.display(),
        raster.plan.covered
    );
    if let Some(p) = &a.positions {
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for (i, q) in maps.positions.iter().enumerate() {
            if maps.coverage[i] != 0 {
                lo = lo.min(*q);
                hi = hi.max(*q);
            }
        }
        let mut rgb = vec![0u8; maps.positions.len() * 3];
        for (i, q) in maps.positions.iter().enumerate() {
            if maps.coverage[i] != 0 {
                let c = (*q - lo) / (hi - lo).max(Vec3::splat(1e-6)) * 255.0;
                rgb[i * 3..i * 3 + 3].copy_from_slice(&[c.x as u8, c.y as u8, c.z as u8]);
            }
        }
        write_png_rgb(p, r, r, &rgb)?;
        say!("wrote {}", p.display());
    }
    Ok(())
}
