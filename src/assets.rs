//! Where the committed assets live.

use std::path::PathBuf;

/// Environment variable that overrides the assets folder.
pub const ASSETS_ENV: &str = "DEEPCLOTH_ASSETS";

/// The assets folder: `$DEEPCLOTH_ASSETS` if set, else the repository's `assets/`.
pub fn assets_dir() -> PathBuf {
    std::env::var_os(ASSETS_ENV)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/assets")))
}

/// The body bundle written by `deepcloth assets import-body`.
pub fn body_bundle_path() -> PathBuf {
    assets_dir().join("body").join("hm08.dcbody")
}

/// A committed motion clip by name (`01_01`, `01_03`, `Boxing_Toes`).
pub fn pose_clip_path(name: &str) -> PathBuf {
    assets_dir().join("poses").join(format!("{name}.bvh"))
}
