//! Times AnimNet's forward pass for a few configurations beside one large convolution: burn's
//! on flex (whole, and one shard a thread) against the CPU kernels of `animnet_cpu`.

use burn::prelude::*;
use deepcloth::dataset::AnimInput;
use deepcloth_nets::AnimNetConfig;
use deepcloth_nets::animnet_model::{AnimModel, conv_reference_gflops, read_run};

#[path = "common/timing.rs"]
mod timing;
use timing::mean_seconds as time;

fn main() {
    let device = Device::flex();
    let batch: usize = std::env::args()
        .nth(1)
        .and_then(|b| b.parse().ok())
        .unwrap_or(32);
    let configs = [
        ("shipped", AnimNetConfig::new(2)),
        ("no norm", AnimNetConfig::new(2).with_norm(false)),
        ("motion", AnimNetConfig::new(2).with_motion(true)),
        ("stem stride 2", AnimNetConfig::new(2).with_stem_stride(2)),
        (
            "stem stride 2, stem 16",
            AnimNetConfig::new(2).with_stem_stride(2).with_stem(16),
        ),
        (
            "stem stride 2, wide",
            AnimNetConfig::new(2)
                .with_stem_stride(2)
                .with_stem(16)
                .with_widths(vec![32, 64, 128, 192]),
        ),
        ("stem 16", AnimNetConfig::new(2).with_stem(16)),
        (
            "3 levels",
            AnimNetConfig::new(2).with_widths(vec![16, 32, 64]),
        ),
    ];
    println!(
        "one large convolution: {:.1} GFLOP/s",
        conv_reference_gflops(&device)
    );
    for (name, cfg) in configs {
        let net = cfg.init(&device);
        let r = cfg.res;
        let rand = |c: usize| {
            Tensor::<4>::random(
                [batch, c, r, r],
                burn::tensor::Distribution::Default,
                &device,
            )
        };
        let (g, b, s) = (rand(2), rand(cfg.body_channels()), rand(3));
        let t = time(3, || {
            net.forward(g.clone(), b.clone(), s.clone())
                .into_data()
                .try_into_vec::<f32>()
        });
        println!(
            "{name} batch {batch}: {:.3} GFLOP; forward {:.2} ms a sample ({:.1} GFLOP/s, {:.0} a second)",
            cfg.flops() / 1e9,
            t * 1e3 / batch as f64,
            cfg.flops() * batch as f64 / t / 1e9,
            batch as f64 / t
        );
        let mut run = read_run(RUN).expect("the run below reads");
        run.net = cfg.clone();
        let kernels = AnimModel::from_parts(run.clone(), net.clone(), &device);
        assert!(
            kernels.on_cpu_kernels(),
            "the CPU kernels take every AnimNet"
        );
        let mut model = AnimModel::from_parts(run, net, &device).with_burn_cpu();
        let texels = r * r;
        let sample = [
            vec![0.5; 2 * texels],
            vec![0.1; cfg.body_channels() * texels],
            vec![0.0; 3 * texels],
        ];
        let inputs: Vec<AnimInput<'_>> = (0..batch)
            .map(|_| AnimInput {
                rest: &sample[0],
                body: &sample[1],
                skinned: &sample[2],
            })
            .collect();
        let threads = rayon::current_num_threads();
        let mut best = f64::INFINITY;
        for shards in [1, threads] {
            model = model.with_shards(shards);
            let t = time(3, || model.predict(&inputs).expect("predicts"));
            best = best.min(t);
            println!(
                "  burn predict, {shards} shard(s): {:.2} ms a sample ({:.0} a second)",
                t * 1e3 / batch as f64,
                batch as f64 / t
            );
        }
        let t = time(3, || kernels.predict(&inputs).expect("predicts"));
        println!(
            "  CPU kernels predict, {threads} parts: {:.2} ms a sample ({:.0} a second, {:.1} GFLOP/s, {:.2}× burn's best)",
            t * 1e3 / batch as f64,
            batch as f64 / t,
            cfg.flops() * batch as f64 / t / 1e9,
            best / t
        );
    }
}

/// A run around the configurations above.
const RUN: &[u8] = br#"{"net": {"garment_channels": 2},
    "train": {"steps": 1, "batch": 1, "lr": 0.001, "lr_min": 1e-05, "warmup": 1,
        "seed": 1, "val_every": 1, "val_samples": 1, "checkpoint_minutes": 5.0},
    "data": {"dir": "x", "manifest_sha256": "ab", "kind": "all",
        "encoding": "bidistance", "tau": 8.0}}"#;
