//! Convolution blocks shared by the networks: a ResNet basic block (He et al. 2016) that halves
//! the resolution, and a decoder stage of nearest up-sampling and convolution (the paper's
//! "stacked up-sampling layers with convolution layers", Sec. 9).

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::interpolate::{Interpolate2d, Interpolate2dConfig, InterpolateMode};
use burn::nn::{GroupNorm, GroupNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;

/// Groups of the group norms: batches here are small, so batch statistics would be noisy.
fn groups(channels: usize) -> usize {
    [8, 4, 2, 1]
        .into_iter()
        .find(|g| channels.is_multiple_of(*g))
        .unwrap_or(1)
}

/// Multiply-adds ×2 of a `k`×`k` convolution from `ci` to `co` channels at `side`².
pub fn conv_flops(side: usize, ci: usize, co: usize, k: usize) -> f64 {
    2.0 * (side * side * ci * co * k * k) as f64
}

/// A 3×3 convolution with "same" padding and the given stride.
pub fn conv3x3(cin: usize, cout: usize, stride: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([cin, cout], [3, 3])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
        .init(device)
}

/// A group norm over `channels`, or none.
pub fn norm(channels: usize, on: bool, device: &Device) -> Option<GroupNorm> {
    on.then(|| GroupNormConfig::new(groups(channels), channels).init(device))
}

/// Applies an optional norm.
pub fn apply(norm: &Option<GroupNorm>, x: Tensor<4>) -> Tensor<4> {
    match norm {
        Some(n) => n.forward(x),
        None => x,
    }
}

/// A residual block that halves the resolution: conv(stride 2)–norm–ReLU–conv–norm, plus a
/// strided 1×1 projection of the input, then ReLU.
#[derive(Module, Debug)]
pub struct ResDown {
    pub(crate) conv1: Conv2d,
    pub(crate) norm1: Option<GroupNorm>,
    pub(crate) conv2: Conv2d,
    pub(crate) norm2: Option<GroupNorm>,
    pub(crate) skip: Conv2d,
}

impl ResDown {
    /// A block from `cin` to `cout` channels, with group norms when `normed`.
    pub fn new(cin: usize, cout: usize, normed: bool, device: &Device) -> Self {
        ResDown {
            conv1: conv3x3(cin, cout, 2, device),
            norm1: norm(cout, normed, device),
            conv2: conv3x3(cout, cout, 1, device),
            norm2: norm(cout, normed, device),
            skip: Conv2dConfig::new([cin, cout], [1, 1])
                .with_stride([2, 2])
                .init(device),
        }
    }

    /// # Shapes
    /// - input: `[batch, cin, H, W]`
    /// - output: `[batch, cout, H/2, W/2]`
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = relu(apply(&self.norm1, self.conv1.forward(x.clone())));
        let y = apply(&self.norm2, self.conv2.forward(y));
        relu(y + self.skip.forward(x))
    }
}

/// A decoder stage: nearest ×2 up-sampling, conv–norm–ReLU.
#[derive(Module, Debug)]
pub struct UpConv {
    up: Interpolate2d,
    conv: Conv2d,
    norm: Option<GroupNorm>,
}

impl UpConv {
    /// A stage from `cin` to `cout` channels, with a group norm when `normed`.
    pub fn new(cin: usize, cout: usize, normed: bool, device: &Device) -> Self {
        UpConv {
            up: Interpolate2dConfig::new()
                .with_scale_factor(Some([2.0, 2.0]))
                .with_mode(InterpolateMode::Nearest)
                .init(),
            conv: conv3x3(cin, cout, 1, device),
            norm: norm(cout, normed, device),
        }
    }

    /// # Shapes
    /// - input: `[batch, cin, H, W]`
    /// - output: `[batch, cout, 2H, 2W]`
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        relu(apply(&self.norm, self.conv.forward(self.up.forward(x))))
    }
}
