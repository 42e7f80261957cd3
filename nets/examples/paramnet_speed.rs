//! Times ParamNet's forward pass and training step on flex for a few configurations.

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use deepcloth_nets::{ParamNetConfig, paramnet_loss};

#[path = "common/timing.rs"]
mod timing;
use timing::mean_seconds as time;

fn main() {
    let device = Device::flex();
    let ad = device.clone().autodiff();
    let batch: usize = std::env::args()
        .nth(1)
        .and_then(|b| b.parse().ok())
        .unwrap_or(32);
    let configs = [
        ("default", ParamNetConfig::new(2)),
        ("no norm", ParamNetConfig::new(2).with_norm(false)),
        (
            "stem 8",
            ParamNetConfig::new(2)
                .with_stem(8)
                .with_widths(vec![16, 64, 128, 128]),
        ),
    ];
    for (name, cfg) in configs {
        let valid = cfg.init(&device);
        let x = Tensor::<4>::random(
            [batch, 2, 64, 64],
            burn::tensor::Distribution::Default,
            &device,
        );
        let enc = time(3, || valid.encode(x.clone()).into_data());
        let z = valid.encode(x.clone());
        let dec = time(3, || valid.decode(z.clone()).into_data());
        let mut net = cfg.init(&ad);
        let mut optim = AdamConfig::new().init();
        let xa = Tensor::<4>::random([batch, 2, 64, 64], burn::tensor::Distribution::Default, &ad);
        let region = Tensor::<4>::ones([batch, 1, 64, 64], &ad);
        let step = time(3, || {
            let (_, out) = net.forward(xa.clone());
            let loss = paramnet_loss(out, xa.clone(), region.clone(), 1.0);
            let grads = GradientsParams::from_grads(loss.total.backward(), &net);
            net = optim.step(1e-3, net.clone(), grads);
        });
        println!(
            "{name} batch {batch}: {:.3} GFLOP; encode {:.1} ms, decode {:.1} ms a sample; train step {:.1} ms a sample ({:.1} GFLOP/s at 3x)",
            cfg.flops() / 1e9,
            enc * 1e3 / batch as f64,
            dec * 1e3 / batch as f64,
            step * 1e3 / batch as f64,
            3.0 * cfg.flops() * batch as f64 / step / 1e9
        );
    }
}
