//! Times the shipped AnimNet's 3×3 convolutions on burn flex against the same ones on NHWC activations (nine shifted slices, one matmul over the whole batch), and checks that they agree.
//!
//! `cargo build --release --workspace --example conv_nhwc`, then
//! `RAYON_NUM_THREADS=1 target/release/examples/conv_nhwc [BATCH]` (one thread, as one of the
//! runtime's batch shards runs; default batch 16). Built with the workspace's features, it
//! reuses the test build's dependencies. Figures in BENCHMARKS.md.
use burn::nn::PaddingConfig2d;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::prelude::*;
use burn::tensor::s;

#[path = "common/timing.rs"]
mod timing;

/// Mean milliseconds of `f` over `reps` runs after one warm-up.
fn time<T>(reps: usize, f: impl FnMut() -> T) -> f64 {
    timing::mean_seconds(reps, f) * 1e3
}

/// A 3×3 convolution (padding 1) on NHWC activations: the weights flattened once to
/// `[9·cin, cout]` in (ky, kx, c) order, the bias as `[1, cout]`.
struct NhwcConv3x3 {
    weight: Tensor<2>,
    bias: Tensor<2>,
    stride: usize,
}

impl NhwcConv3x3 {
    fn from_burn(conv: &Conv2d, stride: usize) -> Self {
        let w = conv.weight.val(); // [cout, cin, 3, 3]
        let [cout, cin, _, _] = w.dims();
        let weight = w.permute([2, 3, 1, 0]).reshape([9 * cin, cout]);
        let bias = conv
            .bias
            .as_ref()
            .expect("the probe's convolutions have a bias")
            .val()
            .reshape([1, cout]);
        NhwcConv3x3 {
            weight,
            bias,
            stride,
        }
    }

    /// # Shapes
    /// - x: `[batch, H, W, cin]`
    /// - output: `[batch, H/stride, W/stride, cout]`
    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let [b, h, w, c] = x.dims();
        let (st, cout) = (self.stride, self.weight.dims()[1]);
        let (ho, wo) = (h.div_ceil(st), w.div_ceil(st));
        let padded = Tensor::<4>::zeros([b, h + 2, w + 2, c], &x.device())
            .slice_assign([0..b, 1..h + 1, 1..w + 1, 0..c], x);
        let mut taps = Vec::with_capacity(9);
        for ky in 0..3 {
            for kx in 0..3 {
                let (y1, x1) = (ky + (ho - 1) * st + 1, kx + (wo - 1) * st + 1);
                taps.push(padded.clone().slice(s![.., ky..y1;st, kx..x1;st, ..]));
            }
        }
        let cols = Tensor::cat(taps, 3).reshape([b * ho * wo, 9 * c]);
        (cols.matmul(self.weight.clone()) + self.bias.clone()).reshape([b, ho, wo, cout])
    }
}

fn main() {
    let batch: usize = std::env::args()
        .nth(1)
        .map_or(16, |a| a.parse().expect("BATCH is a number"));
    let d = Device::flex();
    // (input side, cin, cout, stride): the shipped model's 3×3 convolutions at a 64² map
    // (stride-2 stem; widths 32/64/128/192; the decoder's inputs carry their skips).
    let layers = [
        ("stem", 64usize, 11usize, 16usize, 2usize),
        ("down1 a", 32, 16, 32, 2),
        ("down1 b", 16, 32, 32, 1),
        ("down2 a", 16, 32, 64, 2),
        ("down2 b", 8, 64, 64, 1),
        ("down3 a", 8, 64, 128, 2),
        ("down3 b", 4, 128, 128, 1),
        ("down4 a", 4, 128, 192, 2),
        ("down4 b", 2, 192, 192, 1),
        ("up1", 4, 320, 128, 1),
        ("up2", 8, 192, 64, 1),
        ("up3", 16, 96, 32, 1),
        ("up4", 32, 48, 16, 1),
        ("head", 32, 16, 3, 1),
    ];
    println!("batch {batch}; ms for the batch; GFLOP/s");
    let (mut total_flex, mut total_nhwc) = (0.0, 0.0);
    for (name, side, cin, cout, stride) in layers {
        let conv = Conv2dConfig::new([cin, cout], [3, 3])
            .with_stride([stride, stride])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init(&d);
        let nhwc = NhwcConv3x3::from_burn(&conv, stride);
        let x = Tensor::<4>::random(
            [batch, cin, side, side],
            burn::tensor::Distribution::Default,
            &d,
        );
        let x_nhwc = x.clone().permute([0, 2, 3, 1]);
        // The NHWC input is made contiguous once: between NHWC layers it would already be.
        let x_nhwc = Tensor::<4>::from_data(x_nhwc.into_data(), &d);
        let reference = conv.forward(x.clone());
        let ours = nhwc.forward(x_nhwc.clone()).permute([0, 3, 1, 2]);
        let diff: f32 = (reference - ours).abs().max().into_scalar();
        assert!(diff < 1e-4, "{name}: NHWC and flex differ by {diff}");
        let reps = 5;
        let t_flex = time(reps, || conv.forward(x.clone()).into_data());
        let t_nhwc = time(reps, || nhwc.forward(x_nhwc.clone()).into_data());
        let out = side / stride;
        let gflop = 2.0 * (batch * out * out * cin * cout * 9) as f64 / 1e9;
        println!(
            "{name:8} {side:>2}² {cin:>3} -> {cout:>3} /{stride}: flex {t_flex:7.2} ({:5.1}), NHWC {t_nhwc:7.2} ({:5.1}), {:.2}×, max diff {diff:.1e}",
            gflop / t_flex * 1e3,
            gflop / t_nhwc * 1e3,
            t_flex / t_nhwc
        );
        total_flex += t_flex;
        total_nhwc += t_nhwc;
    }
    println!(
        "all 3×3 convolutions: flex {total_flex:.1} ms, NHWC {total_nhwc:.1} ms, {:.2}×",
        total_flex / total_nhwc
    );
}
