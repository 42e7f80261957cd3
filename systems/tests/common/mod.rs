//! Helpers the command-line tests share: run the binary, make a tiny sampled dataset.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `deepcloth` binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_deepcloth");

/// Runs `deepcloth args`, asserting success; its standard output.
pub fn run(args: &[&str]) -> String {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "deepcloth {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// An empty folder `name-PID` in the temporary directory (what an earlier run left there is
/// removed first).
pub fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A tiny sampled dataset in `out`: a top and a pair of trousers on two shapes, `samples`
/// windows of 3 frames of the 16-frame CC_Base fixture (a third random poses), seed `seed`.
pub fn tiny_dataset(out: &Path, samples: &str, seed: &str) -> String {
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/cc_base_002_01_first16.bvh");
    run(&[
        "dataset",
        "--out",
        out.to_str().unwrap(),
        "--garments",
        "style/upper_train_0000,style/lower_train_0000",
        "--clips",
        fixture.to_str().unwrap(),
        "--sample",
        samples,
        "--random-share",
        "0.3",
        "--frames",
        "3",
        "--shapes",
        "2",
        "--seed",
        seed,
    ])
}
