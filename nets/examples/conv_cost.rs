//! Times the single burn ops AnimNet is made of, at its shapes (batch 32): what bounds its
//! forward pass on flex.
use burn::nn::conv::Conv2dConfig;
use burn::nn::interpolate::{Interpolate2dConfig, InterpolateMode};
use burn::nn::{GroupNormConfig, PaddingConfig2d};
use burn::prelude::*;
#[path = "common/timing.rs"]
mod timing;

/// Mean milliseconds of `f` over `reps` runs after one warm-up.
fn time<T>(reps: usize, f: impl FnMut() -> T) -> f64 {
    timing::mean_seconds(reps, f) * 1e3
}
fn main() {
    let d = Device::flex();
    let b = 32;
    for (side, cin, cout) in [
        (64usize, 8usize, 8usize),
        (64, 24, 8),
        (32, 8, 16),
        (32, 48, 16),
        (16, 96, 32),
        (8, 160, 64),
    ] {
        let x = Tensor::<4>::random(
            [b, cin, side, side],
            burn::tensor::Distribution::Default,
            &d,
        );
        let c3 = Conv2dConfig::new([cin, cout], [3, 3])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init(&d);
        let c3s = Conv2dConfig::new([cin, cout], [3, 3])
            .with_stride([2, 2])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init(&d);
        let c1s = Conv2dConfig::new([cin, cout], [1, 1])
            .with_stride([2, 2])
            .init(&d);
        let gn = GroupNormConfig::new(if cin % 8 == 0 { 8 } else { 1 }, cin).init(&d);
        let up = Interpolate2dConfig::new()
            .with_scale_factor(Some([2.0, 2.0]))
            .with_mode(InterpolateMode::Nearest)
            .init();
        let flops = 2.0 * (b * side * side * cin * cout * 9) as f64;
        let t3 = time(3, || c3.forward(x.clone()).into_data());
        println!(
            "{side}² {cin}->{cout}: conv3x3 {t3:.1} ms ({:.1} GFLOP/s), conv3x3/2 {:.1} ms, conv1x1/2 {:.1} ms, groupnorm {:.1} ms, up2 {:.1} ms, cat {:.1} ms, relu {:.1} ms",
            flops / t3 / 1e6,
            time(3, || c3s.forward(x.clone()).into_data()),
            time(3, || c1s.forward(x.clone()).into_data()),
            time(3, || gn.forward(x.clone()).into_data()),
            time(3, || up.forward(x.clone()).into_data()),
            time(3, || Tensor::cat(vec![x.clone(), x.clone()], 1).into_data()),
            time(3, || burn::tensor::activation::relu(x.clone()).into_data()),
        );
    }
}
