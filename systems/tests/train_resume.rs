//! `deepcloth train paramnet` survives `kill -9`: a tiny run killed after its first checkpoint
//! and resumed with `--resume` ends exactly as an uninterrupted run does (same metrics lines,
//! wall times aside, and the same validation losses), and a resume with other arguments is
//! refused. A decoder fine-tune of the finished run keeps its encoder and style space.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_deepcloth");

fn args<'a>(out: &'a Path, data: &'a Path) -> Vec<std::ffi::OsString> {
    let mut v: Vec<std::ffi::OsString> = [
        "train",
        "paramnet",
        "--kind",
        "lower",
        "--train",
        "24",
        "--val",
        "8",
        "--test",
        "4",
        "--steps",
        "60",
        "--batch",
        "4",
        "--no-real",
        "--checkpoint-minutes",
        "0.005",
    ]
    .iter()
    .map(Into::into)
    .collect();
    v.extend(["--out".into(), out.into(), "--data".into(), data.into()]);
    v
}

/// Runs the CLI with `args`, failing the test with its stderr unless it succeeds.
fn succeed(args: &[std::ffi::OsString]) {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Metrics lines without their wall-clock field.
fn metrics(run: &Path) -> Vec<String> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("wall_s");
            v.to_string()
        })
        .collect()
}

#[test]
fn killed_run_resumes_to_the_same_end() {
    let dir = std::env::temp_dir().join(format!("dc-train-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let data = dir.join("styles.dcstyles");
    let (whole, killed) = (dir.join("whole"), dir.join("killed"));
    let ok = Command::new(BIN)
        .args(args(&whole, &data))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(ok.success());

    let mut child = Command::new(BIN)
        .args(args(&killed, &data))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let latest = killed.join("checkpoints/latest");
    while !latest.exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        !killed.join("model.bpk").exists(),
        "the run finished before it was killed; make it longer"
    );
    let mut again = args(&killed, &data);
    again.push("--resume".into());
    succeed(&again);
    assert!(killed.join("model.bpk").exists() && killed.join("loss.png").exists());
    let (a, b) = (metrics(&whole), metrics(&killed));
    assert_eq!(a.len(), 3, "{a:?}");
    assert_eq!(a, b, "the resumed run logged something else");

    // Another recipe in the same folder is refused, naming what to do.
    let mut other = args(&killed, &data);
    other.extend(["--resume".into(), "--lr".into(), "0.01".into()]);
    let out = Command::new(BIN).args(&other).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("same arguments"), "{err}");
    // And a fresh start over an existing run too.
    let out = Command::new(BIN)
        .args(args(&killed, &data))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resume"));

    decoder_finetune_keeps_the_encoder(&dir, &whole, &data);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A decoder fine-tune of the finished `source` (with the band term): the style parameters of
/// a garment are the source's to the last digit (same encoder, same PCA), its decode is not,
/// and a model of another kind is refused.
fn decoder_finetune_keeps_the_encoder(dir: &Path, source: &Path, data: &Path) {
    let tuned = dir.join("tuned");
    let mut a: Vec<std::ffi::OsString> = [
        "train",
        "paramnet",
        "--kind",
        "lower",
        "--steps",
        "12",
        "--batch",
        "4",
        "--mask-band",
        "1",
        "--band-tau",
        "3",
    ]
    .iter()
    .map(Into::into)
    .collect();
    a.extend([
        "--decoder-of".into(),
        source.into(),
        "--data".into(),
        data.into(),
    ]);
    let mut ok = a.clone();
    ok.extend(["--out".into(), tuned.clone().into()]);
    succeed(&ok);
    assert_eq!(
        std::fs::read(source.join("pca.json")).unwrap(),
        std::fs::read(tuned.join("pca.json")).unwrap(),
        "the fine-tune changed the style space"
    );
    let run = |args: &[&str], model: &Path| {
        let out = Command::new(BIN)
            .args(args)
            .arg("--model")
            .arg(model)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let garment = ["--garment", "style/lower_train_0003"];
    // The encoder alone (a latent fit would move with the decoder), and its style parameters
    // only (the line's losses are the decoder's).
    let encode = [&["style", "encode", "--fit-steps", "0"][..], &garment].concat();
    let style = |args: &[&str], model: &Path| -> serde_json::Value {
        serde_json::from_str::<serde_json::Value>(run(args, model).trim()).unwrap()["style"].clone()
    };
    assert_eq!(
        style(&encode, source),
        style(&encode, &tuned),
        "the encoder moved"
    );
    let eval = [&["eval", "paramnet"][..], &garment].concat();
    assert_ne!(
        run(&eval, source),
        run(&eval, &tuned),
        "the decoder did not learn"
    );
    // A fine-tune of the fine-tune keeps the first model's encoder and says whose it is.
    let again = dir.join("tuned_again");
    let mut b = a.clone();
    b[13] = tuned.clone().into();
    b.extend(["--out".into(), again.clone().into()]);
    succeed(&b);
    assert_eq!(
        style(&encode, source),
        style(&encode, &again),
        "the encoder moved"
    );
    let decoder_of = |model: &Path| -> serde_json::Value {
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(model.join("run.json")).unwrap()).unwrap();
        json["decoder_of"].clone()
    };
    assert!(decoder_of(&tuned).get("encoder_sha256").is_none());
    assert_eq!(
        decoder_of(&again)["encoder_sha256"],
        decoder_of(&tuned)["model_sha256"],
        "the second fine-tune does not name the first model's encoder"
    );

    let mut wrong = a.clone();
    wrong[3] = "upper".into();
    wrong.extend(["--out".into(), dir.join("wrong").into()]);
    let out = Command::new(BIN).args(&wrong).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("a lower model, not upper"), "{err}");
}
