//! The networks on flex (CPU) and on wgpu give the same outputs within 1e-3: a ParamNet built
//! on flex, saved and loaded on wgpu; the shipped ParamNet, AnimNet and InferNet loaded on both;
//! and the latent fit's gradient steps (autodiff) on both. Needs the `wgpu` feature and a
//! Vulkan or Metal device (on a machine without a GPU, lavapipe from Debian
//! `mesa-vulkan-drivers`):
//!
//! `cargo test --release -p deepcloth-nets --features wgpu --test flex_wgpu -- --nocapture`
#![cfg(feature = "wgpu")]

use burn::prelude::*;
use deepcloth_nets::animnet_model::AnimModel;
use deepcloth_nets::infernet_train::InferModel;
use deepcloth_nets::latent_fit::{LatentFit, fit_latents};
use deepcloth_nets::{ParamNetConfig, StyleModel};
use std::path::PathBuf;

fn gpu() -> Device {
    Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)
}

fn models() -> PathBuf {
    deepcloth::assets::assets_dir().join("models")
}

/// Deterministic values in [-1, 1).
fn values(n: usize, salt: usize) -> Vec<f32> {
    (0..n)
        .map(|i| (((i + salt) * 7919) % 1000) as f32 / 500.0 - 1.0)
        .collect()
}

fn vec_of<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec().unwrap()
}

/// The largest difference between `a` and `b`, printed, and checked against `tol`.
fn agree(what: &str, a: &[f32], b: &[f32], tol: f32) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let worst = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0f32, f32::max);
    let scale = a.iter().fold(0f32, |m, x| m.max(x.abs()));
    println!(
        "{what}: flex vs wgpu largest difference {worst:e} over {} values (largest value {scale:.3})",
        a.len()
    );
    assert!(worst < tol, "{what}: flex and wgpu differ by {worst}");
}

#[test]
fn paramnet_agrees_on_flex_and_wgpu() {
    let flex = Device::flex();
    let cfg = ParamNetConfig::new(2)
        .with_res(32)
        .with_widths(vec![16, 32, 32]);
    flex.seed(3);
    let net = cfg.init(&flex);
    let dir = std::env::temp_dir().join(format!("dc-flex-wgpu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("net.bpk");
    net.clone().save_file(&path).unwrap();
    let on_gpu = cfg.init(&gpu()).load_file(&path);
    let x = values(4 * 2 * 32 * 32, 0);
    let run = |device: &Device, net: &deepcloth_nets::ParamNet| -> Vec<f32> {
        let t = Tensor::<4>::from_data(TensorData::new(x.clone(), [4, 2, 32, 32]), device);
        let (z, out) = net.forward(t);
        let mut v = vec_of(z);
        v.extend(vec_of(out));
        v
    };
    agree(
        "a ParamNet built on flex",
        &run(&flex, &net),
        &run(&gpu(), &on_gpu),
        1e-3,
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_shipped_paramnet_decodes_and_fits_alike_on_flex_and_wgpu() {
    let dir = StyleModel::folder_in(&models(), deepcloth::garment::GarmentKind::Upper);
    let cpu = StyleModel::load(&dir, &Device::flex()).unwrap();
    let on_gpu = StyleModel::load(&dir, &gpu()).unwrap();
    // The style space's mean and a step along its first two components.
    let latents = vec![
        cpu.pca.mean.clone(),
        cpu.edited(&cpu.pca.mean, 0, 1.0).unwrap(),
        cpu.edited(&cpu.pca.mean, 1, -1.5).unwrap(),
    ];
    let maps_cpu = cpu.decode(&latents).unwrap();
    let maps_gpu = on_gpu.decode(&latents).unwrap();
    for (a, b) in maps_cpu.iter().zip(&maps_gpu) {
        agree("the shipped tops ParamNet's decode", &a.data, &b.data, 1e-3);
    }
    // Ten gradient steps on the latent, the decoder frozen: autodiff on each backend.
    let fit = LatentFit {
        steps: 10,
        ..LatentFit::chosen(deepcloth::garment::GarmentKind::Upper)
    };
    let refs: Vec<&deepcloth::garment::MapTensor> = maps_cpu.iter().collect();
    let a = fit_latents(&cpu, &refs, fit).unwrap();
    let b = fit_latents(&on_gpu, &refs, fit).unwrap();
    let flat = |f: &[deepcloth_nets::latent_fit::FittedLatent]| -> Vec<f32> {
        f.iter()
            .flat_map(|l| l.z.iter().copied().chain([l.loss_encoded, l.loss_fitted]))
            .collect()
    };
    agree("ten latent-fit steps", &flat(&a), &flat(&b), 1e-3);
}

#[test]
fn the_shipped_animnet_agrees_on_flex_and_wgpu() {
    let dir = models().join("animnet");
    // Burn's forward on both (the flex model's own CPU kernels are checked against burn's
    // forward in the crate's unit tests).
    let cpu = AnimModel::load(&dir, &Device::flex()).unwrap();
    let on_gpu = AnimModel::load(&dir, &gpu()).unwrap();
    let cfg = &cpu.run.net;
    let (b, r) = (2, cfg.res);
    let run = |m: &AnimModel| -> Vec<f32> {
        let t = |c: usize, salt: usize, scale: f32| {
            let v: Vec<f32> = values(b * c * r * r, salt)
                .into_iter()
                .map(|x| x * scale)
                .collect();
            Tensor::<4>::from_data(TensorData::new(v, [b, c, r, r]), &m.device)
        };
        vec_of(m.net.forward(
            t(cfg.garment_channels, 1, 1.0),
            t(cfg.body_channels(), 2, 1.0),
            t(3, 3, 0.05),
        ))
    };
    agree("the shipped AnimNet", &run(&cpu), &run(&on_gpu), 1e-3);
}

#[test]
fn the_shipped_infernet_agrees_on_flex_and_wgpu() {
    let dir = models().join("infernet_upper");
    let cpu = InferModel::load(&dir, &Device::flex()).unwrap();
    let on_gpu = InferModel::load(&dir, &gpu()).unwrap();
    let features = cpu.run.net.point_features();
    let (b, n, m) = (2, 512, 256);
    let run = |model: &InferModel| -> Vec<f32> {
        let t = |points: usize, f: usize, salt: usize| {
            let v: Vec<f32> = values(b * points * f, salt)
                .into_iter()
                .map(|x| x * 0.5)
                .collect();
            Tensor::<3>::from_data(TensorData::new(v, [b, points, f]), &model.device)
        };
        vec_of(
            model
                .net
                .forward(t(n, features.scan(), 4), t(m, features.body(), 5)),
        )
    };
    agree("the shipped tops InferNet", &run(&cpu), &run(&on_gpu), 1e-3);
}
