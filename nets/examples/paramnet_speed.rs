//! Times ParamNet's forward pass and training step on flex for a few widths and batch sizes.

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use deepcloth_nets::{ParamNetConfig, paramnet_loss};
use std::time::Instant;

fn main() {
    let device = Device::flex();
    let ad = device.clone().autodiff();
    let configs = [
        ("default 16/32/64/128/128", ParamNetConfig::new(2)),
        ("no norm", ParamNetConfig::new(2).with_norm(false)),
        (
            "narrow 8/16/32/64/128",
            ParamNetConfig::new(2)
                .with_stem(8)
                .with_widths(vec![16, 32, 64, 128]),
        ),
    ];
    for (name, cfg) in configs {
        for batch in [32usize] {
            let net = cfg.init(&ad);
            let mut optim = AdamConfig::new().init();
            let x =
                Tensor::<4>::random([batch, 2, 64, 64], burn::tensor::Distribution::Default, &ad);
            let region = Tensor::<4>::ones([batch, 1, 64, 64], &ad);
            let mut net = net;
            let steps = 6;
            let mut t = 0.0;
            for s in 0..steps {
                let t0 = Instant::now();
                let (_, out) = net.forward(x.clone());
                let loss = paramnet_loss(out, x.clone(), region.clone(), 1.0);
                let grads = GradientsParams::from_grads(loss.total.backward(), &net);
                net = optim.step(1e-3, net, grads);
                let _: f32 = loss.map.into_scalar();
                if s > 0 {
                    t += t0.elapsed().as_secs_f64();
                }
            }
            let step = t / (steps - 1) as f64;
            let valid = net.valid();
            let xv = Tensor::<4>::random(
                [batch, 2, 64, 64],
                burn::tensor::Distribution::Default,
                &device,
            );
            let _ = valid.forward(xv.clone());
            let t0 = Instant::now();
            for _ in 0..5 {
                let (z, _) = valid.forward(xv.clone());
                let _: Vec<f32> = z.into_data().try_into_vec().unwrap();
            }
            let fwd = t0.elapsed().as_secs_f64() / 5.0;
            println!(
                "{name} batch {batch}: {:.3} GFLOP fwd; train step {:.0} ms ({:.1} ms a sample, {:.1} GFLOP/s at 3x fwd); forward {:.1} ms a sample ({:.1} GFLOP/s)",
                cfg.flops() / 1e9,
                step * 1e3,
                step * 1e3 / batch as f64,
                3.0 * cfg.flops() * batch as f64 / step / 1e9,
                fwd * 1e3 / batch as f64,
                cfg.flops() * batch as f64 / fwd / 1e9
            );
        }
    }
}
