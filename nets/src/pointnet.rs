//! The PointNet baseline of AnimNet's comparison (the paper's Sec. 9): the posed garment's
//! per-vertex offsets from its points and the posed body's points, with no maps. Each branch is
//! a shared per-point MLP with max pooling (Qi et al. 2017): the body branch pools the body's
//! points into a body code, the garment branch pools its points' features into a garment code;
//! a per-point head reads each garment point's own features beside both codes.
//!
//! Like AnimNet's residual variant, it predicts the correction over the garment skinned through
//! its binding from a zero-initialised head, so an untrained baseline is exactly skinning and
//! the two networks start level.

use burn::nn::{Initializer, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;
use deepcloth::dataset::{BODY_POINT_FEATURES, BODY_POINTS, GARMENT_POINT_FEATURES};

/// The baseline's hyper-parameters.
#[derive(Config, Debug, PartialEq)]
pub struct PointNetConfig {
    /// Widths of the garment points' shared MLP.
    #[config(default = "vec![32, 64]")]
    pub garment: Vec<usize>,
    /// Width of the garment code (one more shared layer, then max pooling).
    #[config(default = 64)]
    pub garment_code: usize,
    /// Widths of the body points' shared MLP (the last is the body code).
    #[config(default = "vec![32, 64, 128]")]
    pub body: Vec<usize>,
    /// Width of the per-point head's hidden layer.
    #[config(default = 64)]
    pub head: usize,
}

pub(crate) fn mlp(input: usize, widths: &[usize], device: &Device) -> Vec<Linear> {
    let mut prev = input;
    widths
        .iter()
        .map(|&w| {
            let l = LinearConfig::new(prev, w).init(device);
            prev = w;
            l
        })
        .collect()
}

pub(crate) fn apply_mlp(layers: &[Linear], mut x: Tensor<3>) -> Tensor<3> {
    for l in layers {
        x = relu(l.forward(x));
    }
    x
}

impl PointNetConfig {
    /// Checks the sizes.
    pub fn validate(&self) -> Result<(), String> {
        if self.garment.is_empty()
            || self.body.is_empty()
            || self.garment_code == 0
            || self.head == 0
        {
            return Err(format!(
                "PointNet config {self:?}: empty widths or zero sizes"
            ));
        }
        Ok(())
    }

    /// Builds the network on `device`; panics on a configuration
    /// [`validate`](Self::validate) refuses.
    pub fn init(&self, device: &Device) -> PointNet {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
        let local = *self.garment.last().expect("validated");
        let body_code = *self.body.last().expect("validated");
        PointNet {
            garment: mlp(GARMENT_POINT_FEATURES, &self.garment, device),
            garment_code: LinearConfig::new(local, self.garment_code).init(device),
            body: mlp(BODY_POINT_FEATURES, &self.body, device),
            head: LinearConfig::new(local + self.garment_code + body_code, self.head).init(device),
            out: LinearConfig::new(self.head, 3)
                .with_initializer(Initializer::Zeros)
                .init(device),
        }
    }

    /// Multiply-adds ×2 of one forward pass over a garment of `points` points.
    pub fn flops(&self, points: usize) -> f64 {
        let chain = |input: usize, widths: &[usize]| {
            let mut prev = input;
            widths
                .iter()
                .map(|&w| {
                    let m = prev * w;
                    prev = w;
                    m
                })
                .sum::<usize>()
        };
        let local = *self.garment.last().unwrap_or(&0);
        let body_code = *self.body.last().unwrap_or(&0);
        let per_garment_point = chain(GARMENT_POINT_FEATURES, &self.garment)
            + local * self.garment_code
            + (local + self.garment_code + body_code) * self.head
            + self.head * 3;
        let per_body_point = chain(BODY_POINT_FEATURES, &self.body);
        2.0 * (points * per_garment_point + BODY_POINTS * per_body_point) as f64
    }
}

/// The network. Build it with [`PointNetConfig::init`].
#[derive(Module, Debug)]
pub struct PointNet {
    garment: Vec<Linear>,
    garment_code: Linear,
    body: Vec<Linear>,
    head: Linear,
    out: Linear,
}

impl PointNet {
    /// Per-point corrections over the skinned offsets, in shift units. A batch pads its
    /// garments to one size by repeating points, which max pooling ignores.
    ///
    /// # Shapes
    /// - garment: `[batch, N, GARMENT_POINT_FEATURES]`
    /// - body: `[batch, BODY_POINTS, BODY_POINT_FEATURES]`
    /// - output: `[batch, N, 3]`
    pub fn forward(&self, garment: Tensor<3>, body: Tensor<3>) -> Tensor<3> {
        let n = garment.dims()[1];
        let local = apply_mlp(&self.garment, garment);
        let code = relu(self.garment_code.forward(local.clone()))
            .max_dim(1)
            .repeat_dim(1, n);
        let body = apply_mlp(&self.body, body).max_dim(1).repeat_dim(1, n);
        let x = Tensor::cat(vec![local, code, body], 2);
        self.out.forward(relu(self.head.forward(x)))
    }
}

/// L1 between predicted and simulated offsets over the points `mask` marks (padding is 0),
/// averaged over those points and the three channels.
///
/// # Shapes
/// - pred, target: `[batch, N, 3]`; mask: `[batch, N, 1]`
/// - output: `[1]`
pub fn pointnet_loss(pred: Tensor<3>, target: Tensor<3>, mask: Tensor<3>) -> Tensor<1> {
    let points = mask.clone().sum().clamp_min(1.0);
    ((pred - target).abs() * mask).sum() / (points * 3.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_a_zero_start_padding_that_pooling_ignores_and_flops_near_animnets() {
        let device = Device::flex();
        let cfg = PointNetConfig::new();
        let net = cfg.init(&device);
        let g = Tensor::<3>::random(
            [2, 50, GARMENT_POINT_FEATURES],
            burn::tensor::Distribution::Default,
            &device,
        );
        let b = Tensor::<3>::random(
            [2, BODY_POINTS, BODY_POINT_FEATURES],
            burn::tensor::Distribution::Default,
            &device,
        );
        let out = net.forward(g.clone(), b.clone());
        assert_eq!(out.dims(), [2, 50, 3]);
        let zero: f32 = out.abs().max().into_scalar();
        assert_eq!(zero, 0.0, "the untrained baseline is skinning");
        // Pooling ignores repeated points: with a trained-looking (non-zero) head, padding a
        // garment by repeating its points leaves its own points' outputs unchanged.
        let mut net = net;
        net.out = LinearConfig::new(cfg.head, 3).init(&device);
        let a = net.forward(g.clone(), b.clone());
        let padded = Tensor::cat(vec![g.clone(), g.clone().slice([0..2, 0..10])], 1);
        let p = net.forward(padded, b).slice([0..2, 0..50]);
        let gap: f32 = (a - p).abs().max().into_scalar();
        assert!(gap < 1e-5, "{gap}");
        // Within 2x of AnimNet's 0.087 GFLOP at a typical garment's 2,500 vertices.
        let f = cfg.flops(2500) / 1e9;
        assert!(f > 0.04 && f < 0.17, "{f} GFLOP");
    }

    #[test]
    fn the_loss_ignores_padding() {
        let device = Device::flex();
        let pred = Tensor::<3>::ones([1, 2, 3], &device);
        let target = Tensor::<3>::zeros([1, 2, 3], &device);
        let mask = Tensor::<3>::from_floats([[[1.0], [0.0]]], &device);
        let l: f32 = pointnet_loss(pred, target, mask).into_scalar();
        assert!((l - 1.0).abs() < 1e-6);
    }
}
