//! AnimNet (the paper's Sec. 6): a UNet from a garment's rest map and the posed body's
//! root-frame normal map to the garment's posed shift map. Encoder: a stem, then one residual
//! block a level, each halving the resolution; decoder: nearest ×2 up-sampling, concatenation
//! with the encoder's map of the same size (the skip), convolution, up to a 3×3 head.
//!
//! Beyond the paper, the network may predict the residual over the garment skinned through its
//! binding: the skinned shift map is then an input, and the output is added to it. The head
//! starts at zero, so an untrained residual network is exactly the skinning baseline.

use crate::blocks::{ResDown, apply, conv3x3, norm};
use crate::conv_gru::ConvGru;
use burn::nn::conv::Conv2d;
use burn::nn::interpolate::{Interpolate2d, Interpolate2dConfig, InterpolateMode};
use burn::nn::{GroupNorm, Initializer};
use burn::prelude::*;
use burn::tensor::activation::relu;

/// AnimNet's hyper-parameters.
#[derive(Config, Debug, PartialEq)]
pub struct AnimNetConfig {
    /// Rest-map channels: 2 for body-UV garments (distance, encoded mask), 4 for skirts on the
    /// cylinder (x, y, z, encoded mask).
    pub garment_channels: usize,
    /// Texels per side.
    #[config(default = 64)]
    pub res: usize,
    /// Width of the full-resolution stem.
    #[config(default = 8)]
    pub stem: usize,
    /// Encoder widths, one a level (the decoder mirrors them).
    #[config(default = "vec![16, 32, 64, 96]")]
    pub widths: Vec<usize>,
    /// Predict the residual over the skinned shift map (an extra 3-channel input).
    #[config(default = true)]
    pub residual: bool,
    /// Group norms after the convolutions.
    #[config(default = true)]
    pub norm: bool,
    /// Stride of the stem: 1 runs it at the map's resolution, 2 at half of it (the decoder
    /// then ends at half resolution and its output is up-sampled, bilinearly, before it is
    /// added to the skinned map). On flex, convolutions with few channels at 64² cost far
    /// more than their FLOPs, so 2 is about 3.5 times as fast at the same widths (BENCHMARKS.md).
    #[config(default = 1)]
    pub stem_stride: usize,
    /// The body input carries its motion maps after its normals (three channels a lag of
    /// `motion_lag_frames`), for dynamics.
    #[config(default = false)]
    pub motion: bool,
    /// Lags of the motion maps, frames at 30 fps (`deepcloth::uv::MOTION_LAG_FRAMES` by default).
    #[config(default = "deepcloth::uv::MOTION_LAG_FRAMES.to_vec()")]
    pub motion_lag_frames: Vec<usize>,
    /// The body input carries the posed body's position map after its normals (before any
    /// motion maps; `deepcloth::uv::POSITION_CHANNELS` more channels), so the network sees
    /// where each body point is, not only which way it faces.
    #[config(default = false)]
    pub positions: bool,
    /// The body input ends with the garment's residual one frame before (3 channels; from the
    /// simulation in training, from the network's own last output at run time): an
    /// autoregressive network, which sees where the cloth has been, not only how the body
    /// moves.
    #[config(default = false)]
    pub previous: bool,
    /// Channels of a recurrent state at the bottleneck ([`ConvGru`]), carried from frame to
    /// frame through a sequence; 0 for a feed-forward network. A recurrent network runs on
    /// whole sequences ([`AnimNet::forward_sequences`]) or on parts of them from the state
    /// the part before left ([`AnimNet::forward_sequences_from`]).
    #[config(default = 0)]
    pub recurrent: usize,
}

/// Channels of the body's normal map.
pub const BODY_CHANNELS: usize = 3;
pub use deepcloth::uv::{MOTION_CHANNELS, POSITION_CHANNELS};
/// Channels of a shift map.
pub const SHIFT_CHANNELS: usize = 3;

impl AnimNetConfig {
    /// Channels of the body input: its normals, its position map when `positions`, its
    /// motion maps when `motion`, and the previous frame's residual when `previous`.
    pub fn body_channels(&self) -> usize {
        BODY_CHANNELS
            + if self.positions { POSITION_CHANNELS } else { 0 }
            + if self.previous { SHIFT_CHANNELS } else { 0 }
            + if self.motion {
                3 * self.motion_lag_frames.len()
            } else {
                0
            }
    }

    /// Lags of the motion maps, seconds.
    pub fn motion_lags_s(&self) -> Vec<f32> {
        deepcloth::uv::motion_lags_in_seconds(&self.motion_lag_frames)
    }

    /// `data` opened with the body inputs this network reads.
    pub fn body_inputs_of<'m>(
        &self,
        data: deepcloth::dataset::AnimDataset<'m>,
    ) -> deepcloth::dataset::AnimDataset<'m> {
        data.with_motion(self.motion)
            .with_motion_lags(&self.motion_lags_s())
            .with_positions(self.positions)
            .with_previous(self.previous)
    }

    /// Why `data` does not give the body inputs this network reads, if it does not.
    pub fn body_inputs_mismatch(
        &self,
        data: &deepcloth::dataset::AnimDataset<'_>,
    ) -> Option<String> {
        let lags_differ = self.motion && data.motion_lags() != self.motion_lags_s().as_slice();
        (data.motion() != self.motion
            || data.positions() != self.positions
            || data.previous() != self.previous
            || lags_differ)
            .then(|| {
                format!(
                    "{}: opened with motion maps {} (lags {:?} s), position maps {} and the previous frame {}, the network reads them {} (lags {:?} s), {} and {}",
                    data.dir.display(),
                    data.motion(),
                    data.motion_lags(),
                    data.positions(),
                    data.previous(),
                    self.motion,
                    self.motion_lags_s(),
                    self.positions,
                    self.previous
                )
            })
    }

    /// Input channels: the rest map, the body input, and the skinned shifts when residual.
    pub fn input_channels(&self) -> usize {
        self.garment_channels
            + self.body_channels()
            + if self.residual { SHIFT_CHANNELS } else { 0 }
    }

    /// Checks that the configuration describes a network that can be built.
    pub fn validate(&self) -> Result<(), String> {
        if self.widths.is_empty()
            || self.garment_channels < 2
            || self.stem == 0
            || !(self.stem_stride == 1 || self.stem_stride == 2)
            || (self.motion
                && (self.motion_lag_frames.is_empty() || self.motion_lag_frames.contains(&0)))
            || (self.recurrent > 0 && self.previous)
        {
            return Err(format!(
                "AnimNet config {self:?}: empty widths, zero sizes, a stem stride not 1 or 2, \
                 motion maps without lags or with a zero lag, or a recurrent state beside the \
                 previous frame's residual"
            ));
        }
        if !self.res.is_power_of_two()
            || ((self.res / self.stem_stride.max(1)) >> self.widths.len()) < 2
        {
            return Err(format!(
                "AnimNet at {}² with {} levels: the resolution must be a power of two that \
                 halves to at least 2",
                self.res,
                self.widths.len()
            ));
        }
        Ok(())
    }

    /// Builds the network on `device`; panics on a configuration [`validate`](Self::validate)
    /// refuses.
    pub fn init(&self, device: &Device) -> AnimNet {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
        let mut down = Vec::new();
        let mut prev = self.stem;
        for &w in &self.widths {
            down.push(ResDown::new(prev, w, self.norm, device));
            prev = w;
        }
        let mut up = Vec::new();
        for i in (0..self.widths.len()).rev() {
            let skip = if i > 0 { self.widths[i - 1] } else { self.stem };
            up.push(SkipUp::new(prev, skip, skip, self.norm, device));
            prev = skip;
        }
        let mut head = conv3x3(self.stem, SHIFT_CHANNELS, 1, device);
        if self.residual {
            // Zero weights and bias: the untrained network adds nothing to the skinned shifts.
            head = burn::nn::conv::Conv2dConfig::new([self.stem, SHIFT_CHANNELS], [3, 3])
                .with_padding(burn::nn::PaddingConfig2d::Explicit(1, 1, 1, 1))
                .with_initializer(Initializer::Zeros)
                .init(device);
        }
        AnimNet {
            stem: conv3x3(self.input_channels(), self.stem, self.stem_stride, device),
            stem_norm: norm(self.stem, self.norm, device),
            down,
            up,
            head,
            up_out: (self.stem_stride == 2).then(|| {
                Interpolate2dConfig::new()
                    .with_scale_factor(Some([2.0, 2.0]))
                    .with_mode(InterpolateMode::Linear)
                    .init()
            }),
            gru: (self.recurrent > 0).then(|| {
                ConvGru::new(
                    *self.widths.last().expect("validated"),
                    self.recurrent,
                    device,
                )
            }),
            residual: self.residual,
        }
    }

    /// Multiply-adds ×2 of one forward pass of one sample.
    pub fn flops(&self) -> f64 {
        let conv = crate::blocks::conv_flops;
        let top = self.res / self.stem_stride.max(1);
        let mut f = conv(top, self.input_channels(), self.stem, 3);
        let (mut side, mut prev) = (top, self.stem);
        for &w in &self.widths {
            side /= 2;
            f += conv(side, prev, w, 3) + conv(side, w, w, 3) + conv(side, prev, w, 1);
            prev = w;
        }
        let prev_bottom = prev;
        for i in (0..self.widths.len()).rev() {
            let skip = if i > 0 { self.widths[i - 1] } else { self.stem };
            side *= 2;
            f += conv(side, prev + skip, skip, 3);
            prev = skip;
        }
        if self.recurrent > 0 {
            f += ConvGru::flops(top >> self.widths.len(), prev_bottom, self.recurrent);
        }
        f + conv(top, self.stem, SHIFT_CHANNELS, 3)
    }
}

/// A decoder stage: nearest ×2 up-sampling, concatenation with the skip, conv–norm–ReLU.
#[derive(Module, Debug)]
pub struct SkipUp {
    up: Interpolate2d,
    pub(crate) conv: Conv2d,
    pub(crate) norm: Option<GroupNorm>,
}

impl SkipUp {
    /// A stage from `cin` channels (plus `skip` from the encoder) to `cout`.
    pub fn new(cin: usize, skip: usize, cout: usize, normed: bool, device: &Device) -> Self {
        SkipUp {
            up: Interpolate2dConfig::new()
                .with_scale_factor(Some([2.0, 2.0]))
                .with_mode(InterpolateMode::Nearest)
                .init(),
            conv: conv3x3(cin + skip, cout, 1, device),
            norm: norm(cout, normed, device),
        }
    }

    /// # Shapes
    /// - x: `[batch, cin, H, W]`, skip: `[batch, skip, 2H, 2W]`
    /// - output: `[batch, cout, 2H, 2W]`
    pub fn forward(&self, x: Tensor<4>, skip: Tensor<4>) -> Tensor<4> {
        let x = Tensor::cat(vec![self.up.forward(x), skip], 1);
        relu(apply(&self.norm, self.conv.forward(x)))
    }
}

/// The network. Build it with [`AnimNetConfig::init`].
#[derive(Module, Debug)]
pub struct AnimNet {
    pub(crate) stem: Conv2d,
    pub(crate) stem_norm: Option<GroupNorm>,
    pub(crate) down: Vec<ResDown>,
    pub(crate) up: Vec<SkipUp>,
    pub(crate) head: Conv2d,
    pub(crate) up_out: Option<Interpolate2d>,
    /// The recurrent bottleneck, when the config has `recurrent`.
    pub(crate) gru: Option<ConvGru>,
    pub(crate) residual: bool,
}

impl AnimNet {
    /// The posed shift map, in the units of its skinned input (metres over
    /// `deepcloth::garment::SHIFT_SCALE_M` for body-UV garments).
    ///
    /// # Shapes
    /// - garment: `[batch, garment_channels, R, R]` (the rest map tensor)
    /// - body: `[batch, body_channels, R, R]` (root-frame normals, then the motion maps when
    ///   the config has `motion`)
    /// - skinned: `[batch, 3, R, R]` (the skinned shift map; used only when residual)
    /// - output: `[batch, 3, R, R]`
    ///
    /// A recurrent network reads each sample as the first frame of a sequence (a zero state).
    pub fn forward(&self, garment: Tensor<4>, body: Tensor<4>, skinned: Tensor<4>) -> Tensor<4> {
        self.forward_sequences(garment, body, skinned, 1)
    }

    /// The shift maps of whole sequences of `steps` frames, sequence-major (frame `t` of
    /// sequence `s` at `s * steps + t`), each begun from a zero state: the frames run through
    /// the encoder and decoder together, and one after another only through the recurrent
    /// bottleneck. A feed-forward network gives what [`Self::forward`] does.
    ///
    /// # Shapes
    /// - garment, body, skinned: as [`Self::forward`]'s, with `batch * steps` samples
    /// - output: `[batch * steps, 3, R, R]`
    pub fn forward_sequences(
        &self,
        garment: Tensor<4>,
        body: Tensor<4>,
        skinned: Tensor<4>,
        steps: usize,
    ) -> Tensor<4> {
        self.forward_sequences_from(garment, body, skinned, steps, None)
            .0
    }

    /// [`Self::forward_sequences`] from the states `state` an earlier part of the same
    /// sequences left (`None`: they begin here), with the states after the last frame (`None`
    /// for a feed-forward network): sequences run in parts, down to one frame at a time
    /// (`steps` 1).
    ///
    /// # Shapes
    /// - garment, body, skinned: as [`Self::forward`]'s, with `batch * steps` samples
    /// - state: `[batch, recurrent, R / 2^levels / stem_stride, …]`
    /// - output: (`[batch * steps, 3, R, R]`, the state's shape)
    pub fn forward_sequences_from(
        &self,
        garment: Tensor<4>,
        body: Tensor<4>,
        skinned: Tensor<4>,
        steps: usize,
        state: Option<Tensor<4>>,
    ) -> (Tensor<4>, Option<Tensor<4>>) {
        let x = if self.residual {
            Tensor::cat(vec![garment, body, skinned.clone()], 1)
        } else {
            Tensor::cat(vec![garment, body], 1)
        };
        let mut x = relu(apply(&self.stem_norm, self.stem.forward(x)));
        let mut skips = vec![x.clone()];
        for d in &self.down {
            x = d.forward(x);
            skips.push(x.clone());
        }
        skips.pop(); // the bottom itself
        let (mut x, state) = match &self.gru {
            Some(gru) => {
                let (y, s) = gru.sequences_from(x, steps, state);
                (y, Some(s))
            }
            None => (x, None),
        };
        for u in &self.up {
            x = u.forward(x, skips.pop().expect("one skip a level"));
        }
        let mut out = self.head.forward(x);
        if let Some(up) = &self.up_out {
            out = up.forward(out);
        }
        (if self.residual { skinned + out } else { out }, state)
    }

    /// Whether the network carries a state from frame to frame.
    pub fn is_recurrent(&self) -> bool {
        self.gru.is_some()
    }
}

/// The paper's loss: L1 between predicted and ground-truth shift maps inside `region` (the
/// ground-truth mask and its dilation ring, which boundary vertices read), averaged over the
/// region's texels and the three channels. `region` may hold non-negative weights instead of
/// 0 and 1 (the vertices' footprint: `AnimSample::loss_weights`); the loss is then the
/// weighted mean.
///
/// # Shapes
/// - pred, target: `[batch, 3, R, R]`; region: `[batch, 1, R, R]`, at least 0
/// - output: `[1]`
pub fn animnet_loss(pred: Tensor<4>, target: Tensor<4>, region: Tensor<4>) -> Tensor<1> {
    let weight = region.clone().sum().clamp_min(1.0);
    let diff = (pred - target).abs() * region;
    diff.sum() / (weight * SHIFT_CHANNELS as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_flops_and_an_untrained_residual_net_that_is_the_skinned_input() {
        let device = Device::flex();
        let cfg = AnimNetConfig::new(2).with_res(16).with_widths(vec![8, 16]);
        let net = cfg.init(&device);
        let g = Tensor::<4>::random([2, 2, 16, 16], burn::tensor::Distribution::Default, &device);
        let b = Tensor::<4>::random([2, 3, 16, 16], burn::tensor::Distribution::Default, &device);
        let s = Tensor::<4>::random([2, 3, 16, 16], burn::tensor::Distribution::Default, &device);
        let out = net.forward(g.clone(), b.clone(), s.clone());
        assert_eq!(out.dims(), [2, 3, 16, 16]);
        let diff: f32 = (out - s.clone()).abs().max().into_scalar();
        assert_eq!(
            diff, 0.0,
            "zero head: the residual net starts as the skinned baseline"
        );
        let plain = cfg.clone().with_residual(false).init(&device);
        assert_eq!(
            plain.forward(g.clone(), b, s.clone()).dims(),
            [2, 3, 16, 16]
        );
        let moving = cfg.clone().with_motion(true).with_positions(true);
        assert_eq!(
            moving.input_channels(),
            cfg.input_channels() + MOTION_CHANNELS + POSITION_CHANNELS
        );
        let longer = moving.clone().with_motion_lag_frames(vec![1, 4, 12]);
        assert_eq!(longer.input_channels(), moving.input_channels() + 3);
        assert_eq!(longer.motion_lags_s()[2], 12.0 / 30.0);
        assert!(
            moving
                .clone()
                .with_motion_lag_frames(vec![])
                .validate()
                .is_err()
        );
        assert!(
            moving
                .clone()
                .with_motion_lag_frames(vec![0, 4])
                .validate()
                .is_err()
        );
        let bm = Tensor::<4>::random(
            [2, moving.body_channels(), 16, 16],
            burn::tensor::Distribution::Default,
            &device,
        );
        assert_eq!(
            moving.init(&device).forward(g, bm, s).dims(),
            [2, 3, 16, 16]
        );
        // The shipped size stays within the CPU budget (0.1 GFLOP a sample at 64²).
        let shipped = AnimNetConfig::new(2);
        assert!(shipped.flops() < 0.1e9, "{} GFLOP", shipped.flops() / 1e9);
        assert!(shipped.flops() > 0.03e9, "{} GFLOP", shipped.flops() / 1e9);
    }

    #[test]
    fn a_recurrent_net_over_whole_sequences_is_the_same_net_stepped_frame_by_frame() {
        let device = Device::flex();
        let cfg = AnimNetConfig::new(2)
            .with_res(16)
            .with_widths(vec![8, 16])
            .with_recurrent(4);
        assert!(cfg.clone().with_previous(true).validate().is_err());
        assert!(
            cfg.flops()
                > AnimNetConfig::new(2)
                    .with_res(16)
                    .with_widths(vec![8, 16])
                    .flops()
        );
        let mut net = cfg.init(&device);
        assert!(net.is_recurrent());
        // A state that reaches the output, so the frames before matter.
        let gru = net.gru.as_mut().unwrap();
        gru.project = burn::nn::conv::Conv2dConfig::new([4, 16], [1, 1]).init(&device);
        net.head = conv3x3(8, SHIFT_CHANNELS, 1, &device);
        let rand = |c: usize| {
            Tensor::<4>::random([6, c, 16, 16], burn::tensor::Distribution::Default, &device)
        };
        let (g, b, s) = (rand(2), rand(3), rand(3));
        // Two sequences of three frames, sequence-major.
        let all = net.forward_sequences(g.clone(), b.clone(), s.clone(), 3);
        assert_eq!(all.dims(), [6, 3, 16, 16]);
        let mut state = None;
        for t in 0..3 {
            let pick = |x: &Tensor<4>| x.clone().narrow(0, 3 + t, 1);
            let (y, next) = net.forward_sequences_from(pick(&g), pick(&b), pick(&s), 1, state);
            state = next;
            let gap: f32 = (y - all.clone().narrow(0, 3 + t, 1))
                .abs()
                .max()
                .into_scalar();
            assert!(gap < 1e-5, "frame {t}: {gap}");
        }
        let alone = net.forward(g.narrow(0, 4, 1), b.narrow(0, 4, 1), s.narrow(0, 4, 1));
        let gap: f32 = (alone - all.narrow(0, 4, 1)).abs().max().into_scalar();
        assert!(
            gap > 0.0,
            "a frame after the first reads the state the frames before left"
        );
    }

    #[test]
    fn the_loss_counts_only_the_region() {
        let device = Device::flex();
        let pred = Tensor::<4>::ones([1, 3, 2, 2], &device);
        let target = Tensor::<4>::zeros([1, 3, 2, 2], &device);
        let region = Tensor::<4>::from_floats([[[[1.0, 0.0], [0.0, 0.0]]]], &device);
        let l: f32 = animnet_loss(pred, target, region).into_scalar();
        assert!((l - 1.0).abs() < 1e-6);
    }
}
