//! InferNet (the paper's Sec. 7): a garment's latent in ParamNet's space from a posed, partial
//! scan and the body inside it. Two PointNet branches (shared per-point MLPs and max pooling,
//! Qi et al. 2017), one over the scan's points and one over the body's, joined by fully
//! connected layers to the latent z. Points are in the body's root frame, so the latent does
//! not depend on where the body stands or which way it faces.

use crate::pointnet::{apply_mlp, mlp};
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;

/// InferNet's hyper-parameters.
#[derive(Config, Debug, PartialEq)]
pub struct InferNetConfig {
    /// Output size: ParamNet's latent size, or the style parameters' count.
    pub latent: usize,
    /// Widths of the scan branch's shared MLP (the last is its code).
    #[config(default = "vec![64, 128, 256]")]
    pub scan: Vec<usize>,
    /// Widths of the body branch's shared MLP (the last is its code).
    #[config(default = "vec![32, 64, 128]")]
    pub body: Vec<usize>,
    /// Widths of the fully connected layers after the two codes.
    #[config(default = "vec![256]")]
    pub head: Vec<usize>,
    /// What each point carries; `None` (the runs made before this field) is
    /// [`ScanFeatures::Position`]. Use [`InferNetConfig::point_features`].
    #[config(default = "None")]
    pub features: Option<ScanFeatures>,
}

/// What InferNet sees of each point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScanFeatures {
    /// Root-frame positions only, as in the paper: scan and body points 3 features each.
    Position,
    /// Beside the position, each scan point's place on the body carried to the rest pose
    /// (`BodyAnchor`: rest anchor, rest point, signed distance) and each body point's rest
    /// position: scan points 10 features, body points 6. The pose then barely shows in what
    /// the scan branch sees, so unseen poses and styles are less far from training.
    BodyAnchored,
}

impl ScanFeatures {
    /// Features of a scan point.
    pub fn scan(self) -> usize {
        match self {
            ScanFeatures::Position => 3,
            ScanFeatures::BodyAnchored => 10,
        }
    }

    /// Features of a body point.
    pub fn body(self) -> usize {
        match self {
            ScanFeatures::Position => 3,
            ScanFeatures::BodyAnchored => 6,
        }
    }
}

impl InferNetConfig {
    /// What each point carries.
    pub fn point_features(&self) -> ScanFeatures {
        self.features.unwrap_or(ScanFeatures::Position)
    }

    /// Checks the sizes.
    pub fn validate(&self) -> Result<(), String> {
        if self.scan.is_empty() || self.body.is_empty() || self.latent == 0 {
            return Err(format!(
                "InferNet config {self:?}: empty widths or zero sizes"
            ));
        }
        Ok(())
    }

    /// Builds the network on `device`; panics on a configuration
    /// [`validate`](Self::validate) refuses.
    pub fn init(&self, device: &Device) -> InferNet {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
        let codes = self.scan.last().expect("validated") + self.body.last().expect("validated");
        InferNet {
            scan: mlp(self.point_features().scan(), &self.scan, device),
            body: mlp(self.point_features().body(), &self.body, device),
            head: mlp(codes, &self.head, device),
            out: LinearConfig::new(*self.head.last().unwrap_or(&codes), self.latent).init(device),
        }
    }

    /// Multiply-adds ×2 of one forward pass over `scan` and `body` points.
    pub fn flops(&self, scan: usize, body: usize) -> f64 {
        let chain = |input: usize, widths: &[usize]| {
            let mut prev = input;
            let mut m = 0;
            for &w in widths {
                m += prev * w;
                prev = w;
            }
            m
        };
        let codes = self.scan.last().unwrap_or(&0) + self.body.last().unwrap_or(&0);
        let head = chain(codes, &self.head) + self.head.last().unwrap_or(&codes) * self.latent;
        2.0 * (scan * chain(self.point_features().scan(), &self.scan)
            + body * chain(self.point_features().body(), &self.body)
            + head) as f64
    }
}

/// The network. Build it with [`InferNetConfig::init`].
#[derive(Module, Debug)]
pub struct InferNet {
    scan: Vec<Linear>,
    body: Vec<Linear>,
    head: Vec<Linear>,
    out: Linear,
}

impl InferNet {
    /// The latent of each scan. A batch pads its scans to one size by repeating points, which
    /// max pooling ignores.
    ///
    /// # Shapes
    /// - scan: `[batch, N, F]`, body: `[batch, M, G]` (`F`, `G` from [`ScanFeatures`])
    /// - output: `[batch, latent]`
    pub fn forward(&self, scan: Tensor<3>, body: Tensor<3>) -> Tensor<2> {
        let s = apply_mlp(&self.scan, scan).max_dim(1);
        let b = apply_mlp(&self.body, body).max_dim(1);
        let x = apply_mlp(&self.head, Tensor::cat(vec![s, b], 2));
        let [batch, _, _] = x.dims();
        let z = self.out.forward(x);
        let latent = z.dims()[2];
        z.reshape([batch, latent])
    }
}

/// The paper's loss: L1 between predicted and true latents, averaged.
///
/// # Shapes
/// - pred, target: `[batch, latent]`
/// - output: `[1]`
pub fn infernet_loss(pred: Tensor<2>, target: Tensor<2>) -> Tensor<1> {
    (pred - target).abs().mean()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_padding_that_pooling_ignores_and_a_cpu_sized_cost() {
        let device = Device::flex();
        let cfg = InferNetConfig::new(64);
        let net = cfg.init(&device);
        let scan = Tensor::<3>::random([2, 300, 3], burn::tensor::Distribution::Default, &device);
        let body = Tensor::<3>::random([2, 100, 3], burn::tensor::Distribution::Default, &device);
        let z = net.forward(scan.clone(), body.clone());
        assert_eq!(z.dims(), [2, 64]);
        let padded = Tensor::cat(vec![scan.clone(), scan.slice([0..2, 0..50])], 1);
        let gap: f32 = (net.forward(padded, body) - z).abs().max().into_scalar();
        assert!(gap < 1e-5, "{gap}");
        // A few hundred MFLOP a scan at most (2,048 scan points, 1,024 body points).
        let f = cfg.flops(2048, 1024) / 1e9;
        assert!(f > 0.05 && f < 0.4, "{f} GFLOP");
    }

    #[test]
    fn the_loss_is_the_mean_absolute_gap() {
        let device = Device::flex();
        let a = Tensor::<2>::from_floats([[1.0, 3.0]], &device);
        let b = Tensor::<2>::from_floats([[0.0, 0.0]], &device);
        let l: f32 = infernet_loss(a, b).into_scalar();
        assert!((l - 2.0).abs() < 1e-6);
    }
}
