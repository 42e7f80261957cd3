//! A convolutional GRU (Ballas et al. 2016): a recurrent state with a spatial layout, updated
//! from one frame's features at a time, for AnimNet's recurrent bottleneck. The cloth at a
//! frame carries what the body did since the sequence began (it swings after the body stops);
//! a feed-forward network reads only a few lags of the body's motion.
//!
//! Each step: z, r = σ(conv([x, h])), n = tanh(conv([x, r ⊙ h])), h' = (1 − z) ⊙ h + z ⊙ n,
//! and the features passed on are x + P(h'), with P a 1×1 convolution that starts at zero, so
//! an untrained GRU passes its input on unchanged.

use crate::blocks::{conv_flops, conv3x3};
use burn::nn::Initializer;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::prelude::*;
use burn::tensor::activation::{sigmoid, tanh};

/// The recurrent bottleneck.
#[derive(Module, Debug)]
pub struct ConvGru {
    /// Update and reset gates from the input and the state.
    pub(crate) gates: Conv2d,
    /// The candidate state from the input and the reset state.
    pub(crate) candidate: Conv2d,
    /// The state's contribution to the features passed on (zero at first).
    pub(crate) project: Conv2d,
    pub(crate) hidden: usize,
}

impl ConvGru {
    /// A GRU over `channels` input channels with a `hidden`-channel state.
    pub fn new(channels: usize, hidden: usize, device: &Device) -> Self {
        ConvGru {
            gates: conv3x3(channels + hidden, 2 * hidden, 1, device),
            candidate: conv3x3(channels + hidden, hidden, 1, device),
            project: Conv2dConfig::new([hidden, channels], [1, 1])
                .with_initializer(Initializer::Zeros)
                .init(device),
            hidden,
        }
    }

    /// Multiply-adds ×2 of one step at `side`² over `channels` input channels.
    pub fn flops(side: usize, channels: usize, hidden: usize) -> f64 {
        let conv = |ci, co, k| conv_flops(side, ci, co, k);
        conv(channels + hidden, 2 * hidden, 3)
            + conv(channels + hidden, hidden, 3)
            + conv(hidden, channels, 1)
    }

    /// One step: the features passed on and the new state.
    ///
    /// # Shapes
    /// - x: `[batch, channels, H, W]`; state: `[batch, hidden, H, W]` (`None`: zeros)
    /// - output: (`[batch, channels, H, W]`, `[batch, hidden, H, W]`)
    pub fn step(&self, x: Tensor<4>, state: Option<Tensor<4>>) -> (Tensor<4>, Tensor<4>) {
        let [b, _, h, w] = x.dims();
        let state = state.unwrap_or_else(|| Tensor::zeros([b, self.hidden, h, w], &x.device()));
        let zr = sigmoid(
            self.gates
                .forward(Tensor::cat(vec![x.clone(), state.clone()], 1)),
        );
        let z = zr.clone().narrow(1, 0, self.hidden);
        let r = zr.narrow(1, self.hidden, self.hidden);
        let n = tanh(
            self.candidate
                .forward(Tensor::cat(vec![x.clone(), r * state.clone()], 1)),
        );
        let next = state.clone() + z * (n - state);
        (x + self.project.forward(next.clone()), next)
    }

    /// Every step of `batch` sequences of `steps` frames each, sequence-major (frame `t` of
    /// sequence `s` at `s * steps + t`), each from a zero state.
    ///
    /// # Shapes
    /// - x: `[batch * steps, channels, H, W]`
    /// - output: `[batch * steps, channels, H, W]`
    pub fn sequences(&self, x: Tensor<4>, steps: usize) -> Tensor<4> {
        self.sequences_from(x, steps, None).0
    }

    /// [`Self::sequences`] from the states `state` (`None`: zeros), with the states after
    /// the last step: a sequence run in parts.
    ///
    /// # Shapes
    /// - x: `[batch * steps, channels, H, W]`; state: `[batch, hidden, H, W]`
    /// - output: (`[batch * steps, channels, H, W]`, `[batch, hidden, H, W]`)
    pub fn sequences_from(
        &self,
        x: Tensor<4>,
        steps: usize,
        mut state: Option<Tensor<4>>,
    ) -> (Tensor<4>, Tensor<4>) {
        let [n, c, h, w] = x.dims();
        let steps = steps.max(1);
        let batch = n / steps;
        let x = x.reshape([batch, steps, c, h, w]);
        let mut out = Vec::with_capacity(steps);
        for t in 0..steps {
            let xt = x.clone().narrow(1, t, 1).reshape([batch, c, h, w]);
            let (y, s) = self.step(xt, state);
            state = Some(s);
            out.push(y);
        }
        let last = state.expect("at least one step");
        (Tensor::stack::<5>(out, 1).reshape([n, c, h, w]), last)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_untrained_gru_passes_its_input_on_and_its_state_carries_the_past() {
        let device = Device::flex();
        let gru = ConvGru::new(4, 3, &device);
        let x = Tensor::<4>::random([6, 4, 2, 2], burn::tensor::Distribution::Default, &device);
        let y = gru.sequences(x.clone(), 3);
        let diff: f32 = (y - x.clone()).abs().max().into_scalar();
        assert_eq!(diff, 0.0, "zero projection: the input passes unchanged");
        // Sequence-major: step 1 of sequence 0 depends on its step 0 through the state.
        let (_, s0) = gru.step(x.clone().narrow(0, 0, 1), None);
        let (_, with_past) = gru.step(x.clone().narrow(0, 1, 1), Some(s0));
        let (_, fresh) = gru.step(x.narrow(0, 1, 1), None);
        let gap: f32 = (with_past - fresh).abs().max().into_scalar();
        assert!(gap > 0.0, "the state depends on the frames before");
    }

    #[test]
    fn sequences_are_stepped_one_by_one_in_sequence_major_order() {
        let device = Device::flex();
        let mut gru = ConvGru::new(4, 3, &device);
        gru.project = Conv2dConfig::new([3, 4], [1, 1]).init(&device);
        let x = Tensor::<4>::random([6, 4, 2, 2], burn::tensor::Distribution::Default, &device);
        let all = gru.sequences(x.clone(), 3);
        // In two parts, the second from the first's states: the same.
        let pick =
            |rows: [usize; 2]| Tensor::cat(rows.map(|r| x.clone().narrow(0, r, 1)).to_vec(), 0);
        let (_, mid) = gru.sequences_from(pick([0, 3]), 1, None);
        let (rest, _) = gru.sequences_from(
            Tensor::cat(vec![pick([1, 2]), pick([4, 5])], 0),
            2,
            Some(mid),
        );
        let gap: f32 = (rest.narrow(0, 3, 1) - all.clone().narrow(0, 5, 1))
            .abs()
            .max()
            .into_scalar();
        assert!(gap < 1e-6, "in parts: {gap}");
        // Sequence 1 is rows 3, 4, 5.
        let mut state = None;
        for t in 0..3 {
            let (y, s) = gru.step(x.clone().narrow(0, 3 + t, 1), state);
            state = Some(s);
            let gap: f32 = (y - all.clone().narrow(0, 3 + t, 1))
                .abs()
                .max()
                .into_scalar();
            assert!(gap < 1e-6, "step {t}: {gap}");
        }
    }
}
