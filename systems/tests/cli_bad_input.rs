//! The command line refuses bad arguments with a message before doing any work, never a panic.

/// The crowd and bench commands refuse bad arguments with a message before doing any work,
/// and a crowd too big for its size budget before it runs (nothing is written).
#[test]
fn crowd_and_bench_refuse_bad_arguments() {
    use clap::Parser;
    use deepcloth_systems::cli::{Cli, run};
    let out = std::env::temp_dir().join(format!("dc-bad-crowd-{}", std::process::id()));
    let o = out.to_str().unwrap();
    let err = |args: &[&str]| -> String {
        let mut v = vec!["deepcloth"];
        v.extend_from_slice(args);
        match Cli::try_parse_from(&v) {
            Err(e) => e.to_string(),
            Ok(cli) => run(cli).expect_err("refused").to_string(),
        }
    };
    assert!(err(&["crowd", "--characters", "0", "--out", o]).contains("a crowd needs a character"));
    assert!(err(&["crowd", "--frames", "0", "--out", o]).contains("--frames"));
    assert!(err(&["crowd", "--res", "100", "--out", o]).contains("map resolution 100"));
    assert!(err(&["crowd", "--deform", "cloth", "--out", o]).contains("use skin, sim or neural"));
    let missing = err(&[
        "crowd",
        "--deform",
        "neural",
        "--anim-model",
        "/nonexistent",
        "--out",
        o,
    ]);
    assert!(missing.contains("/nonexistent/model.bpk"), "{missing}");
    let big = err(&[
        "crowd",
        "--characters",
        "2",
        "--frames",
        "400",
        "--max-mb",
        "1",
        "--out",
        o,
    ]);
    assert!(big.contains("over --max-mb 1"), "{big}");
    assert!(
        !out.join("scene.glb").exists(),
        "nothing written for a refused crowd"
    );
    let no_styles = err(&[
        "crowd",
        "--styles",
        "random",
        "--style-models",
        "/nonexistent",
        "--out",
        o,
    ]);
    assert!(
        no_styles.contains("--style-models /nonexistent"),
        "{no_styles}"
    );
    assert!(no_styles.contains("style space"), "{no_styles}");
    let both = err(&[
        "crowd",
        "--styles",
        "random",
        "--outfits",
        "male_worksuit01",
        "--out",
        o,
    ]);
    assert!(both.contains("give one"), "{both}");
    assert!(err(&["crowd", "--styles", "all", "--out", o]).contains("random"));
    // An InferNet decoded by a ParamNet with another encoder (its latents mean nothing there).
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models");
    let path = |name: &str| models.join(name).to_str().unwrap().to_string();
    let other = err(&[
        "eval",
        "infernet",
        "--data",
        "/nonexistent",
        "--model",
        &path("infernet_lower"),
        "--style-model",
        &path("paramnet_upper"),
    ]);
    assert!(other.contains("not the run's style model"), "{other}");
    assert!(err(&["bench", "--characters", "4,x"]).contains("cannot read `x`"));
    assert!(err(&["bench", "--characters", "0"]).contains("--characters"));
    let smooth = err(&["crowd", "--anim-smooth", "skirt=1", "--out", o]);
    assert!(smooth.contains("residual smoothing 1"), "{smooth}");
    assert!(err(&["bench", "--anim-smooth", "coat=0.2"]).contains("garment kind `coat`"));
    let data = out.join("data");
    let d = data.to_str().unwrap();
    let splits = err(&["dataset", "--out", d, "--splits", "test,bogus"]);
    assert!(splits.contains("split `bogus`"), "{splits}");
    assert!(err(&["dataset", "--out", d, "--splits", ","]).contains("names no split"));
    assert!(!data.exists(), "nothing written for a refused dataset");
    let run = out.join("run");
    let r = run.to_str().unwrap();
    for decay in ["-0.1", "NaN"] {
        let flag = format!("--weight-decay={decay}");
        let wd = err(&["train", "animnet", "--data", d, "--out", r, &flag]);
        assert!(
            wd.contains("--weight-decay must be zero or positive"),
            "{wd}"
        );
    }
    assert!(!run.exists(), "nothing written for a refused training run");
}
