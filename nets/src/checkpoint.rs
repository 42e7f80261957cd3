//! Checkpoints of a training run, safe to interrupt at any moment (`kill -9` included): each is
//! written into a temporary folder, renamed into place, and only then named in `latest`
//! (itself replaced atomically); older checkpoints are removed after that. A run folder holds
//! `checkpoints/step-NNNNNNNN/{model.bpk, optim.bpk, state.json}` and `checkpoints/latest`.

use crate::error::{NetError, Result};
use burn::module::Module;
use burn::optim::ModuleOptimizer;
use serde::{Serialize, de::DeserializeOwned};
use std::path::{Path, PathBuf};

fn checkpoints(run: &Path) -> PathBuf {
    run.join("checkpoints")
}

/// Saves `model`, `optim` and `state` as the checkpoint of `step` in `run`.
pub fn save<M: Module, S: Serialize>(
    run: &Path,
    step: u64,
    model: &M,
    optim: &ModuleOptimizer,
    state: &S,
) -> Result<PathBuf> {
    let root = checkpoints(run);
    let name = format!("step-{step:08}");
    let tmp = root.join(format!(".{name}.tmp{}", std::process::id()));
    let done = root.join(&name);
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| deepcloth::Error::io(&tmp, e))?;
    let model_path = tmp.join("model.bpk");
    model
        .clone()
        .save_file(&model_path)
        .map_err(|e| NetError::record(&model_path, format!("{e:?}")))?;
    let optim_path = tmp.join("optim.bpk");
    optim
        .save(&optim_path)
        .map_err(|e| NetError::record(&optim_path, format!("{e:?}")))?;
    let json =
        serde_json::to_vec_pretty(state).map_err(|e| NetError::run(&tmp, format!("state: {e}")))?;
    deepcloth::io::write_atomic(&tmp.join("state.json"), &json)?;
    if done.exists() {
        std::fs::remove_dir_all(&done).map_err(|e| deepcloth::Error::io(&done, e))?;
    }
    std::fs::rename(&tmp, &done).map_err(|e| deepcloth::Error::io(&done, e))?;
    deepcloth::io::write_atomic(&root.join("latest"), name.as_bytes())?;
    // Only now is the new checkpoint the one a resume reads: drop the others.
    if let Ok(rd) = std::fs::read_dir(&root) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n != name && n != "latest" && e.path().is_dir() {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
    Ok(done)
}

/// The checkpoint `latest` names in `run`, if there is one.
pub fn latest(run: &Path) -> Result<Option<PathBuf>> {
    let file = checkpoints(run).join("latest");
    let name = match std::fs::read_to_string(&file) {
        Ok(n) => n,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(deepcloth::Error::io(&file, e).into()),
    };
    let dir = checkpoints(run).join(name.trim());
    if !dir.join("state.json").exists() {
        return Err(NetError::run(
            &file,
            format!("names {} , which is incomplete or missing", dir.display()),
        ));
    }
    Ok(Some(dir))
}

/// Loads a checkpoint into `model` and `optim` (built with the run's configs) and its state.
pub fn load<M: Module, S: DeserializeOwned>(
    dir: &Path,
    model: M,
    optim: ModuleOptimizer,
) -> Result<(M, ModuleOptimizer, S)> {
    let model_path = dir.join("model.bpk");
    let model = model
        .try_load_file(&model_path)
        .map_err(|e| NetError::record(&model_path, format!("{e:?}")))?;
    let optim_path = dir.join("optim.bpk");
    let optim = optim
        .load(&optim_path)
        .map_err(|e| NetError::record(&optim_path, format!("{e:?}")))?;
    let state_path = dir.join("state.json");
    let bytes = std::fs::read(&state_path).map_err(|e| deepcloth::Error::io(&state_path, e))?;
    let state = serde_json::from_slice(&bytes)
        .map_err(|e| NetError::run(&state_path, format!("state: {e}")))?;
    Ok((model, optim, state))
}
