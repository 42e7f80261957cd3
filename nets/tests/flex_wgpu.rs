//! The same ParamNet on flex (CPU) and on wgpu gives the same outputs within 1e-3: weights are
//! built on flex, saved, and loaded on the wgpu device. Needs the `wgpu` feature and a Vulkan
//! or Metal device (on a machine without a GPU, lavapipe from Debian `mesa-vulkan-drivers`):
//!
//! `cargo test --release -p deepcloth-nets --features wgpu --test flex_wgpu`
#![cfg(feature = "wgpu")]

use burn::prelude::*;
use deepcloth_nets::ParamNetConfig;

#[test]
fn paramnet_agrees_on_flex_and_wgpu() {
    let flex = Device::flex();
    let gpu = Device::wgpu(burn::tensor::DeviceKind::DefaultDevice);
    let cfg = ParamNetConfig::new(2)
        .with_res(32)
        .with_widths(vec![16, 32, 32]);
    flex.seed(3);
    let net = cfg.init(&flex);
    let dir = std::env::temp_dir().join(format!("dc-flex-wgpu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("net.bpk");
    net.clone().save_file(&path).unwrap();
    let on_gpu = cfg.init(&gpu).load_file(&path);
    let x: Vec<f32> = (0..4 * 2 * 32 * 32)
        .map(|i| ((i * 7919) % 1000) as f32 / 500.0 - 1.0)
        .collect();
    let run = |device: &Device, net: &deepcloth_nets::ParamNet| -> Vec<f32> {
        let t = Tensor::<4>::from_data(TensorData::new(x.clone(), [4, 2, 32, 32]), device);
        let (z, out) = net.forward(t);
        let mut v: Vec<f32> = z.into_data().try_into_vec().unwrap();
        v.extend(out.into_data().try_into_vec::<f32>().unwrap());
        v
    };
    let (a, b) = (run(&flex, &net), run(&gpu, &on_gpu));
    assert_eq!(a.len(), b.len());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0f32, f32::max);
    println!(
        "flex vs wgpu: largest difference {worst:e} over {} values",
        a.len()
    );
    assert!(worst < 1e-3, "flex and wgpu differ by {worst}");
    std::fs::remove_dir_all(&dir).unwrap();
}
