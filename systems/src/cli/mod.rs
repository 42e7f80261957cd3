//! Subcommands of the `deepcloth` tool, one file each.

mod assets;
mod body;
mod common;
mod dataset;
mod garments;
mod normal_map;
mod retarget_check;
mod roundtrip;
mod sim;
mod uvmap;

use clap::{Parser, Subcommand};
use deepcloth::Result;

/// DeepCloth on the MakeHuman body: body model, pose streams, UV maps.
#[derive(Debug, Parser)]
#[command(name = "deepcloth", version, about)]
pub struct Cli {
    /// What to do; without one, the default job runs (a posed body and its normal map).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Build committed assets from their sources.
    #[command(subcommand)]
    Assets(assets::AssetsCommand),
    /// Write a shaped, posed body as OBJ.
    Body(body::BodyArgs),
    /// Write the root-frame body normal map (and optionally the position map) as PNG.
    NormalMap(normal_map::NormalMapArgs),
    /// Measure retargeting of a BVH clip and render a contact sheet.
    RetargetCheck(retarget_check::RetargetCheckArgs),
    /// List the garments (JSON lines) and render how the outfits split.
    Garments(garments::GarmentsArgs),
    /// Garment to UV maps, to files, and back: resample and regenerate errors.
    Roundtrip(roundtrip::RoundTripArgs),
    /// Simulate a garment on a clip (XPBD) and render a contact sheet.
    Sim(sim::SimArgs),
    /// Generate the training data: garments × shapes × motions, simulated.
    Dataset(dataset::DatasetArgs),
    /// Render a garment's maps (distance, mask, T(mask), body normals) as a PNG strip.
    Uvmap(uvmap::UvMapArgs),
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        None => default_job(),
        Some(Command::Assets(a)) => assets::run(a),
        Some(Command::Body(a)) => body::run(a),
        Some(Command::NormalMap(a)) => normal_map::run(a),
        Some(Command::RetargetCheck(a)) => retarget_check::run(a),
        Some(Command::Garments(a)) => garments::run(a),
        Some(Command::Roundtrip(a)) => roundtrip::run(a),
        Some(Command::Uvmap(a)) => uvmap::run(a),
        Some(Command::Sim(a)) => sim::run(a),
        Some(Command::Dataset(a)) => dataset::run(a),
    }
}

/// The main job with embedded defaults: a CMU frame on the default body, as OBJ and normal map.
fn default_job() -> Result<()> {
    let out = std::path::PathBuf::from("out");
    let obj = out.join("body.obj");
    let png = out.join("normal_map.png");
    body::run(body::BodyArgs {
        shape: String::new(),
        bvh: "01_01".into(),
        frame: 600,
        out: obj.clone(),
        dual_quaternion: false,
        helpers: false,
    })?;
    normal_map::run(normal_map::NormalMapArgs {
        shape: String::new(),
        bvh: "01_01".into(),
        frame: 600,
        res: 128,
        out: png.clone(),
        positions: None,
    })?;
    println!("default job: CMU 01_01 frame 600 on the default hm08 body");
    println!("  posed body:  {}", obj.display());
    println!("  normal map:  {}", png.display());
    Ok(())
}
