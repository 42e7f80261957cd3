//! Times AnimNet's forward pass on flex for a few configurations beside one large convolution.

use burn::prelude::*;
use deepcloth_nets::AnimNetConfig;
use deepcloth_nets::animnet_eval::conv_reference_gflops;
use std::time::Instant;

fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    let _ = f();
    let t0 = Instant::now();
    for _ in 0..reps {
        let _ = f();
    }
    t0.elapsed().as_secs_f64() / reps as f64
}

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
    }
}
