//! Warm starts: a training run that begins from a finished run's weights instead of fresh
//! ones. The start is named by folder and by the sha256 of its `model.bpk`, so a resume, and
//! whoever reads the run's `run.json`, know exactly which weights it began from.

use crate::error::{NetError, Result};
use crate::train_loop::load_run;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// A finished run a training run starts from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WarmStart {
    /// Its run folder.
    pub model: PathBuf,
    /// sha256 of its `model.bpk` when the run began.
    pub model_sha256: String,
}

impl WarmStart {
    /// The warm start from the run folder `source` for the run in `out`. A resume keeps the
    /// one `out/run.json` already names for `source` (its sha256 is the one the run began
    /// with: the source may have changed or gone since); a new run reads the source's weights.
    pub fn for_run(source: &Path, out: &Path, resume: bool) -> Result<Self> {
        let stored = resume
            .then(|| std::fs::read(out.join("run.json")).ok())
            .flatten()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .and_then(|run| serde_json::from_value::<WarmStart>(run["init_from"].clone()).ok())
            .filter(|w| w.model == source);
        match stored {
            Some(w) => Ok(w),
            None => Ok(WarmStart {
                model: source.to_path_buf(),
                model_sha256: file_sha256(&source.join("model.bpk"))?,
            }),
        }
    }

    /// The source's run configuration and the path of its weights, refused unless they are
    /// still the file the run began from. `hint` says what to give when the folder holds no
    /// finished run.
    pub fn open<R: DeserializeOwned>(&self, hint: &str) -> Result<(R, PathBuf)> {
        let (run, path) = load_run(&self.model, hint)?;
        if file_sha256(&path)? != self.model_sha256 {
            return Err(NetError::run(
                &self.model,
                "its model.bpk is not the one the run started from",
            ));
        }
        Ok((run, path))
    }
}

/// The warm start whose weights a run in `dir` loads now: `start`, unless the run resumes
/// from a checkpoint, which holds its weights (the source is read only when a run begins: it
/// may have moved or changed since).
pub fn to_load<'a>(
    start: Option<&'a WarmStart>,
    dir: &Path,
    resume: bool,
) -> Result<Option<&'a WarmStart>> {
    let resuming = resume && crate::checkpoint::latest(dir)?.is_some();
    Ok(start.filter(|_| !resuming))
}

/// sha256 of a file, hex.
pub fn file_sha256(path: &Path) -> Result<String> {
    use sha2::Digest;
    let bytes = std::fs::read(path).map_err(|e| deepcloth::Error::io(path, e))?;
    Ok(sha2::Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resume_keeps_the_stored_start_and_a_changed_source_is_refused() {
        let dir = std::env::temp_dir().join(format!("dc_warm_{}", std::process::id()));
        let (source, out) = (dir.join("source"), dir.join("out"));
        std::fs::create_dir_all(&source).unwrap();
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(source.join("model.bpk"), b"weights one").unwrap();
        std::fs::write(source.join("run.json"), b"{\"n\": 1}").unwrap();
        let first = WarmStart::for_run(&source, &out, false).unwrap();
        let (run, _): (serde_json::Value, _) = first.open("a hint").unwrap();
        assert_eq!(run["n"], 1);
        // The run records its start; the source then changes.
        let stored = serde_json::json!({ "init_from": first });
        std::fs::write(out.join("run.json"), stored.to_string()).unwrap();
        std::fs::write(source.join("model.bpk"), b"weights two").unwrap();
        let resumed = WarmStart::for_run(&source, &out, true).unwrap();
        assert_eq!(resumed, first, "a resume keeps the sha256 it began with");
        let err = resumed.open::<serde_json::Value>("a hint").unwrap_err();
        assert!(err.to_string().contains("not the one"), "{err}");
        // A new run reads the source as it is now.
        let fresh = WarmStart::for_run(&source, &out, false).unwrap();
        assert_ne!(fresh.model_sha256, first.model_sha256);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
