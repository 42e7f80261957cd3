//! `deepcloth assets ...`: rebuild committed assets from their licence-clean sources.

use clap::{Args, Subcommand};
use deepcloth::Result;
use deepcloth::body::{import_body, write_body_assets};
use deepcloth::io::open_source;
use std::path::PathBuf;

/// Asset commands.
#[derive(Debug, Subcommand)]
pub enum AssetsCommand {
    /// Convert hm08 from the `anny` wheel (or its unpacked folder) into assets/body.
    ImportBody(ImportBodyArgs),
}

/// Arguments of `assets import-body`.
#[derive(Debug, Args)]
pub struct ImportBodyArgs {
    /// The wheel `anny-0.6.2-py3-none-any.whl` (or a folder holding its `anny/` tree).
    #[arg(long)]
    pub anny_wheel: PathBuf,
    /// Output folder.
    #[arg(long, default_value_os_t = deepcloth::assets::assets_dir().join("body"))]
    pub out: PathBuf,
}

/// Runs an asset command.
pub fn run(cmd: AssetsCommand) -> Result<()> {
    match cmd {
        AssetsCommand::ImportBody(a) => {
            let mut src = open_source(&a.anny_wheel)?;
            let (bundle, report) = import_body(src.as_mut())?;
            let command = format!(
                "deepcloth assets import-body --anny-wheel {}",
                a.anny_wheel
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default()
            );
            let written = write_body_assets(src.as_mut(), &bundle, &report, &a.out, &command)?;
            for (n, r) in &report.mesh_rows {
                say!("mesh {n}: {r} vertices");
            }
            say!(
                "{} bones, {} anchors, {} targets, {} unweighted rows",
                report.bones,
                report.anchors,
                report.targets,
                report.unweighted_rows
            );
            for w in written {
                let size = std::fs::metadata(&w).map(|m| m.len()).unwrap_or(0);
                say!("wrote {} ({size} bytes)", w.display());
            }
            Ok(())
        }
    }
}
