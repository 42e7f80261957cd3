//! A trained ParamNet ready for use: the network, its PCA style space and the run that made it,
//! loaded from a run folder or a shipped model folder (`run.json`, `model.bpk`, `pca.json`).
//! Maps go in and come out as the core's [`MapTensor`]s with the bi-distance mask encoding,
//! whatever encoding the network was trained with.

use crate::batch::{matrix, rows, stack, unstack};
use crate::error::{NetError, Result};
use crate::paramnet::ParamNet;
use crate::paramnet_train::ParamNetRun;
use crate::pca::Pca;
use burn::prelude::*;
use deepcloth::garment::{GarmentKind, MapTensor};
use deepcloth::uv::MaskEncoding;
use std::path::Path;

/// ParamNet with its style space.
#[derive(Debug)]
pub struct StyleModel {
    /// The run's configuration.
    pub run: ParamNetRun,
    /// The network (no autodiff).
    pub net: ParamNet,
    /// PCA of its training latents.
    pub pca: Pca,
    /// The mask encoding the network reads and writes.
    pub encoding: MaskEncoding,
    /// The device it runs on.
    pub device: Device,
}

/// A JSON file of a run or model folder, its errors naming the file.
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|e| deepcloth::Error::io(path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| NetError::run(path, e.to_string()))
}

impl StyleModel {
    /// The folder of `kind`'s model in a models folder (`paramnet_KIND`), as shipped in
    /// `assets/models`.
    pub fn folder_in(models: &Path, kind: GarmentKind) -> std::path::PathBuf {
        models.join(format!("paramnet_{}", kind.name()))
    }

    /// Loads the model in `dir` onto `device`.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        if !dir.join("model.bpk").exists() {
            return Err(deepcloth::Error::MissingAsset {
                path: dir.join("model.bpk"),
                hint: "train one with `deepcloth train paramnet --kind KIND --out DIR` and pass \
                       that folder"
                    .into(),
            }
            .into());
        }
        let run: ParamNetRun = read_json(&dir.join("run.json"))?;
        run.net.validate().map_err(|e| NetError::run(dir, e))?;
        let pca: Pca = read_json(&dir.join("pca.json"))?;
        if pca.mean.len() != run.net.latent
            || pca.components.iter().any(|c| c.len() != run.net.latent)
        {
            return Err(NetError::run(
                dir.join("pca.json"),
                format!("components are not of the latent size {}", run.net.latent),
            ));
        }
        let path = dir.join("model.bpk");
        let net = run
            .net
            .init(device)
            .try_load_file(&path)
            .map_err(|e| NetError::record(&path, format!("{e:?}")))?;
        let encoding = run.train.mask_encoding()?;
        Ok(StyleModel {
            run,
            net,
            pca,
            encoding,
            device: device.clone(),
        })
    }

    /// The garment kind the model was trained on.
    pub fn kind(&self) -> Result<GarmentKind> {
        Ok(GarmentKind::parse(&self.run.data.kind)?)
    }

    /// Texels per side of the maps it reads and writes.
    pub fn res(&self) -> usize {
        self.run.net.res
    }

    /// Latents of maps (bi-distance encoded).
    pub fn encode(&self, maps: &[&MapTensor]) -> Result<Vec<Vec<f32>>> {
        rows(self.net.encode(self.input(maps)?))
    }

    /// Maps (bi-distance encoded) as the network reads them: checked against its size,
    /// re-encoded to its mask encoding, stacked on its device.
    ///
    /// # Shapes
    /// - output: `[maps, channels, res, res]`
    pub(crate) fn input(&self, maps: &[&MapTensor]) -> Result<Tensor<4>> {
        for m in maps {
            if m.res != self.res() || m.channels != self.run.net.channels {
                return Err(NetError::Input(format!(
                    "a {}-channel {}² map for a model of {}-channel {}² maps",
                    m.channels,
                    m.res,
                    self.run.net.channels,
                    self.res()
                )));
            }
        }
        let encoded: Vec<MapTensor> = maps
            .iter()
            .map(|m| m.reencoded(MaskEncoding::BiDistance, self.encoding))
            .collect();
        let refs: Vec<&MapTensor> = encoded.iter().collect();
        stack(&refs, &self.device)
    }

    /// Maps (bi-distance encoded) of latents.
    pub fn decode(&self, latents: &[Vec<f32>]) -> Result<Vec<MapTensor>> {
        if latents.iter().any(|z| z.len() != self.run.net.latent) {
            return Err(NetError::Input(format!(
                "latents must have {} values",
                self.run.net.latent
            )));
        }
        let out = unstack(self.net.decode(matrix(latents, &self.device)?))?;
        Ok(out
            .into_iter()
            .map(|m| m.reencoded(self.encoding, MaskEncoding::BiDistance))
            .collect())
    }

    /// Style parameters of a latent.
    pub fn style(&self, z: &[f32]) -> Vec<f32> {
        self.pca.project(z)
    }

    /// Latent `z` moved `sigma` sigmas along style component `k`, all else about the garment
    /// kept ([`Pca::moved`]): how a given garment is edited.
    ///
    /// [`Pca::moved`]: crate::pca::Pca::moved
    pub fn edited(&self, z: &[f32], k: usize, sigma: f32) -> Result<Vec<f32>> {
        self.pca.moved(z, k, sigma)
    }

    /// The latent of style parameters (validated: finite, at most one a component).
    pub fn latent(&self, s: &[f32]) -> Result<Vec<f32>> {
        if s.len() > self.pca.components.len() || s.iter().any(|x| !x.is_finite()) {
            return Err(NetError::Input(format!(
                "style parameters must be finite and at most {}",
                self.pca.components.len()
            )));
        }
        Ok(self.pca.reconstruct(s))
    }
}
