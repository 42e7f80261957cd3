//! ParamNet (the paper's Sec. 5): a CNN encoder–decoder from a garment's rest map to a latent
//! z and back to the map and its encoded mask. The encoder is ResNet-style (a stem, then one
//! residual block a level, each halving the resolution, then a linear layer to z); the decoder
//! is a linear layer back to the bottom grid, then nearest up-sampling and convolution stages
//! (Sec. 9), and a 3×3 head. The loss is the paper's: L1 on the map inside the ground-truth mask
//! plus L1 on the encoded mask everywhere.

use crate::blocks::{ResDown, UpConv, apply, conv3x3, norm};
use burn::nn::conv::Conv2d;
use burn::nn::{GroupNorm, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

/// ParamNet's hyper-parameters.
#[derive(Config, Debug, PartialEq)]
pub struct ParamNetConfig {
    /// Map channels: 2 for body-UV garments (distance, mask), 4 for skirts (x, y, z, mask).
    pub channels: usize,
    /// Texels per side; halved once a level down to the bottom grid.
    #[config(default = 64)]
    pub res: usize,
    /// Size of the latent z.
    #[config(default = 64)]
    pub latent: usize,
    /// Width of the stem convolution (full resolution).
    #[config(default = 16)]
    pub stem: usize,
    /// Encoder widths, one a level (the decoder mirrors them).
    #[config(default = "vec![32, 64, 128, 128]")]
    pub widths: Vec<usize>,
    /// Append the texel's normalised (u, v) as two input channels (beyond the paper).
    #[config(default = false)]
    pub coords: bool,
    /// Group norms after the convolutions.
    #[config(default = true)]
    pub norm: bool,
}

impl ParamNetConfig {
    /// The side of the bottom grid.
    pub fn bottom(&self) -> usize {
        self.res >> self.widths.len()
    }

    /// Checks that the configuration describes a network that can be built.
    pub fn validate(&self) -> Result<(), String> {
        if self.widths.is_empty() || self.channels < 2 || self.latent == 0 || self.stem == 0 {
            return Err(format!(
                "ParamNet config {self:?}: empty widths or zero sizes"
            ));
        }
        if !self.res.is_power_of_two() || self.bottom() < 2 {
            return Err(format!(
                "ParamNet at {}² with {} levels: the resolution must be a power of two that \
                 halves to at least 2",
                self.res,
                self.widths.len()
            ));
        }
        Ok(())
    }

    /// Builds the network on `device`; panics on a configuration [`validate`](Self::validate)
    /// refuses (a broken invariant: configs come from code or from a validated file).
    pub fn init(&self, device: &Device) -> ParamNet {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
        let cin = self.channels + if self.coords { 2 } else { 0 };
        let mut down = Vec::new();
        let mut prev = self.stem;
        for &w in &self.widths {
            down.push(ResDown::new(prev, w, self.norm, device));
            prev = w;
        }
        let bottom_channels = prev;
        let cells = bottom_channels * self.bottom() * self.bottom();
        let mut up = Vec::new();
        for i in (0..self.widths.len()).rev() {
            let cout = if i > 0 { self.widths[i - 1] } else { self.stem };
            up.push(UpConv::new(prev, cout, self.norm, device));
            prev = cout;
        }
        ParamNet {
            stem: conv3x3(cin, self.stem, 1, device),
            stem_norm: norm(self.stem, self.norm, device),
            down,
            to_latent: LinearConfig::new(cells, self.latent).init(device),
            from_latent: LinearConfig::new(self.latent, cells).init(device),
            up,
            head: conv3x3(self.stem, self.channels, 1, device),
            bottom: self.bottom(),
            bottom_channels,
            coords: self.coords,
        }
    }

    /// Multiply-adds ×2 of one forward pass (encode and decode) of one sample.
    pub fn flops(&self) -> f64 {
        let cin = (self.channels + if self.coords { 2 } else { 0 }) as f64;
        let conv = |side: usize, ci: f64, co: usize, k: f64| {
            2.0 * (side * side) as f64 * ci * co as f64 * k * k
        };
        let mut f = conv(self.res, cin, self.stem, 3.0);
        let (mut side, mut prev) = (self.res, self.stem);
        for &w in &self.widths {
            side /= 2;
            f += conv(side, prev as f64, w, 3.0)
                + conv(side, w as f64, w, 3.0)
                + conv(side, prev as f64, w, 1.0);
            prev = w;
        }
        let cells = (prev * side * side) as f64;
        f += 4.0 * cells * self.latent as f64;
        for i in (0..self.widths.len()).rev() {
            let cout = if i > 0 { self.widths[i - 1] } else { self.stem };
            side *= 2;
            f += conv(side, prev as f64, cout, 3.0);
            prev = cout;
        }
        f + conv(self.res, self.stem as f64, self.channels, 3.0)
    }
}

/// The network. Build it with [`ParamNetConfig::init`].
#[derive(Module, Debug)]
pub struct ParamNet {
    stem: Conv2d,
    stem_norm: Option<GroupNorm>,
    down: Vec<ResDown>,
    to_latent: Linear,
    from_latent: Linear,
    up: Vec<UpConv>,
    head: Conv2d,
    bottom: usize,
    bottom_channels: usize,
    coords: bool,
}

impl ParamNet {
    /// The encoder E_P.
    ///
    /// # Shapes
    /// - maps: `[batch, channels, res, res]`
    /// - output: `[batch, latent]`
    pub fn encode(&self, maps: Tensor<4>) -> Tensor<2> {
        let x = if self.coords {
            with_coordinates(maps)
        } else {
            maps
        };
        let mut x = relu(apply(&self.stem_norm, self.stem.forward(x)));
        for block in &self.down {
            x = block.forward(x);
        }
        self.to_latent.forward(x.flatten(1, 3))
    }

    /// The decoder D_P: the map and its encoded mask (last channel).
    ///
    /// # Shapes
    /// - z: `[batch, latent]`
    /// - output: `[batch, channels, res, res]`
    pub fn decode(&self, z: Tensor<2>) -> Tensor<4> {
        let [batch, _] = z.dims();
        let mut x = relu(self.from_latent.forward(z)).reshape([
            batch,
            self.bottom_channels,
            self.bottom,
            self.bottom,
        ]);
        for stage in &self.up {
            x = stage.forward(x);
        }
        self.head.forward(x)
    }

    /// Encode then decode.
    ///
    /// # Shapes
    /// - maps: `[batch, channels, res, res]`
    /// - output: z `[batch, latent]` and the decoded maps `[batch, channels, res, res]`
    pub fn forward(&self, maps: Tensor<4>) -> (Tensor<2>, Tensor<4>) {
        let z = self.encode(maps);
        let out = self.decode(z.clone());
        (z, out)
    }
}

/// Appends the texel's normalised coordinates (−1 to 1) as two channels.
///
/// # Shapes
/// - maps: `[batch, c, h, w]`; output: `[batch, c + 2, h, w]`
fn with_coordinates(maps: Tensor<4>) -> Tensor<4> {
    let [batch, _, h, w] = maps.dims();
    let device = maps.device();
    let line = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|i| (2.0 * i as f32 + 1.0) / n as f32 - 1.0)
            .collect()
    };
    let (xs, ys) = (line(w), line(h));
    let mut grid = Vec::with_capacity(2 * h * w);
    grid.extend((0..h * w).map(|i| xs[i % w]));
    grid.extend((0..h * w).map(|i| ys[i / w]));
    let coords =
        Tensor::<4>::from_data(TensorData::new(grid, [1, 2, h, w]), &device).repeat_dim(0, batch);
    Tensor::cat(vec![maps, coords], 1)
}

/// The parts of ParamNet's loss.
#[derive(Debug, Clone)]
pub struct ParamNetLoss {
    /// Map term plus mask term (what is minimised).
    pub total: Tensor<1>,
    /// Mean L1 of the map channels inside the ground-truth mask.
    pub map: Tensor<1>,
    /// Mean L1 of the encoded mask.
    pub mask: Tensor<1>,
}

/// The paper's loss (Eq. 2): L1 on the map inside the ground-truth mask, plus `mask_weight` ×
/// L1 on the encoded mask over every texel. `region` is the mask and the rasterizer's dilation
/// ring past it (1 there, 0 elsewhere): boundary vertices read the ring bilinearly, so the map
/// term covers it too.
///
/// # Shapes
/// - pred, target: `[batch, channels, res, res]`; region: `[batch, 1, res, res]`
pub fn paramnet_loss(
    pred: Tensor<4>,
    target: Tensor<4>,
    region: Tensor<4>,
    mask_weight: f32,
) -> ParamNetLoss {
    let [_, c, _, _] = target.dims();
    let diff = (pred - target).abs();
    let map_diff = diff.clone().narrow(1, 0, c - 1) * region.clone();
    let covered = (region.sum() * (c - 1) as f32).clamp_min(1.0);
    let map = map_diff.sum() / covered;
    let mask_term = diff.narrow(1, c - 1, 1).mean();
    ParamNetLoss {
        total: map.clone() + mask_term.clone() * mask_weight,
        map,
        mask: mask_term,
    }
}

/// Mean L1 of two encoded masks clamped to ±`half_width` (encoded units), over `half_width`:
/// only texels within the band around either boundary count, each as much as the band is
/// narrow. The gradient vanishes where the prediction is past the band on either side.
///
/// # Shapes
/// - pred, target: `[batch, 1, res, res]`; output: `[1]`
pub fn mask_band_loss(pred: Tensor<4>, target: Tensor<4>, half_width: f32) -> Tensor<1> {
    let clamp = |t: Tensor<4>| t.clamp(-half_width, half_width);
    ((clamp(pred) - clamp(target)).abs() / half_width).mean()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(channels: usize) -> ParamNetConfig {
        ParamNetConfig::new(channels)
            .with_res(16)
            .with_latent(8)
            .with_stem(4)
            .with_widths(vec![8, 8])
    }

    #[test]
    fn shapes_follow_the_config() {
        let device = Device::flex();
        for (channels, coords) in [(2, false), (4, true)] {
            let net = small(channels).with_coords(coords).init(&device);
            let x = Tensor::<4>::zeros([3, channels, 16, 16], &device);
            let (z, out) = net.forward(x);
            assert_eq!(z.dims(), [3, 8]);
            assert_eq!(out.dims(), [3, channels, 16, 16]);
        }
        assert!(small(2).with_res(24).validate().is_err());
        assert!(small(2).with_res(4).validate().is_err());
    }

    #[test]
    fn loss_counts_the_map_inside_the_mask_only() {
        let device = Device::flex();
        // Target: map 1 on the left half, mask +1 there and −1 on the right.
        let (r, n) = (4, 16);
        let mut t = vec![0f32; 2 * n];
        for i in 0..n {
            let left = i % r < 2;
            t[i] = if left { 1.0 } else { 0.0 };
            t[n + i] = if left { 1.0 } else { -1.0 };
        }
        let target = Tensor::<4>::from_data(TensorData::new(t.clone(), [1, 2, r, r]), &device);
        // Prediction: map off by 0.5 inside and by 9 outside (ignored); mask exact.
        let mut p = t;
        for (i, x) in p[..n].iter_mut().enumerate() {
            *x += if i % r < 2 { 0.5 } else { 9.0 };
        }
        let pred = Tensor::<4>::from_data(TensorData::new(p, [1, 2, r, r]), &device);
        let region: Vec<f32> = (0..n).map(|i| if i % r < 2 { 1.0 } else { 0.0 }).collect();
        let region = Tensor::<4>::from_data(TensorData::new(region, [1, 1, r, r]), &device);
        let loss = paramnet_loss(pred, target, region, 1.0);
        let map: f32 = loss.map.into_scalar();
        let mask: f32 = loss.mask.into_scalar();
        assert!((map - 0.5).abs() < 1e-6, "{map}");
        assert!(mask.abs() < 1e-6, "{mask}");
    }

    #[test]
    fn flops_count_the_layers() {
        // Stem 16² x 2→4 x 9, one level 8² (4→8 x 9, 8→8 x 9, 4→8 x 1), latent 2 x 2 x 8·8²·2,
        // one up stage 16² x 8→4 x 9, head 16² x 4→2 x 9; all x 2.
        let c = ParamNetConfig::new(2)
            .with_res(16)
            .with_latent(2)
            .with_stem(4)
            .with_widths(vec![8]);
        let want = 2.0
            * (256.0 * 2.0 * 4.0 * 9.0
                + 64.0 * (4.0 * 8.0 * 9.0 + 8.0 * 8.0 * 9.0 + 4.0 * 8.0)
                + 2.0 * 512.0 * 2.0
                + 256.0 * 8.0 * 4.0 * 9.0
                + 256.0 * 4.0 * 2.0 * 9.0);
        assert_eq!(c.flops(), want);
    }
}
