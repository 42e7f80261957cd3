//! AnimNet's forward pass on the CPU with the channels-last kernels of [`crate::nhwc`]: the
//! same function as [`AnimNet::forward`] (a test holds them within 1e-4), built once from a
//! loaded network, run on the calling thread. [`AnimModel`](crate::animnet_model::AnimModel)
//! uses it on the flex device, where burn's per-call convolution setup costs about as much as
//! AnimNet's arithmetic.

use crate::animnet::{AnimNet, AnimNetConfig, SHIFT_CHANNELS};
use crate::error::{NetError, Result};
use crate::nhwc::{Conv, Nhwc, Norm};
use crate::up_cat_conv::UpCatConv;
use burn::nn::interpolate::InterpolateMode;
use deepcloth::dataset::AnimInput;

/// A residual block that halves the resolution (see [`crate::blocks::ResDown`]).
#[derive(Clone, Debug)]
struct Down {
    conv1: Conv,
    norm1: Option<Norm>,
    conv2: Conv,
    norm2: Option<Norm>,
    skip: Conv,
}

/// A decoder stage: nearest ×2, concatenation with the skip, conv–norm–ReLU (the first two
/// folded into the convolution).
#[derive(Clone, Debug)]
struct Up {
    conv: UpCatConv,
    norm: Option<Norm>,
}

/// AnimNet's weights, laid out for the CPU kernels.
#[derive(Clone, Debug)]
pub struct AnimNetCpu {
    stem: Conv,
    stem_norm: Option<Norm>,
    down: Vec<Down>,
    up: Vec<Up>,
    head: Conv,
    /// Bilinear ×2 of the head's output, with or without aligned corners (stem stride 2).
    up_out: Option<bool>,
    residual: bool,
    garment_channels: usize,
    body_channels: usize,
    res: usize,
}

/// Conv–norm–ReLU, the pattern of every stage but the blocks' second half.
fn conv_norm_relu(conv: &Conv, norm: &Option<Norm>, x: &Nhwc) -> Nhwc {
    let mut y = conv.forward(x);
    match norm {
        Some(n) => n.forward(&mut y, true),
        None => y.relu(),
    }
    y
}

impl AnimNetCpu {
    /// The kernels of `net`, which `config` built.
    pub fn new(net: &AnimNet, config: &AnimNetConfig) -> Result<Self> {
        let bad = |e: String| NetError::Input(format!("AnimNet on the CPU kernels: {e}"));
        if net.gru.is_some() {
            // Its state steps frame by frame; it runs on burn.
            return Err(bad("a recurrent bottleneck".into()));
        }
        let conv = |c| Conv::from_burn(c).map_err(bad);
        let norm = |n: &Option<burn::nn::GroupNorm>| -> Result<Option<Norm>> {
            n.as_ref()
                .map(|n| Norm::from_burn(n).map_err(bad))
                .transpose()
        };
        let mut down = Vec::new();
        for d in &net.down {
            down.push(Down {
                conv1: conv(&d.conv1)?,
                norm1: norm(&d.norm1)?,
                conv2: conv(&d.conv2)?,
                norm2: norm(&d.norm2)?,
                skip: conv(&d.skip)?,
            });
        }
        let mut up = Vec::new();
        let mut below = down.last().map_or(0, |d| d.conv2.cout());
        for u in &net.up {
            let c = UpCatConv::new(&conv(&u.conv)?, below).map_err(bad)?;
            below = c.cout();
            up.push(Up {
                conv: c,
                norm: norm(&u.norm)?,
            });
        }
        let up_out = match &net.up_out {
            None => None,
            Some(i) if matches!(i.mode, InterpolateMode::Linear) => Some(i.align_corners),
            Some(i) => return Err(bad(format!("output up-sampling {:?}", i.mode))),
        };
        Ok(AnimNetCpu {
            stem: conv(&net.stem)?,
            stem_norm: norm(&net.stem_norm)?,
            down,
            up,
            head: conv(&net.head)?,
            up_out,
            residual: net.residual,
            garment_channels: config.garment_channels,
            body_channels: config.body_channels(),
            res: config.res,
        })
    }

    /// The shift maps of `inputs` (`[3, R, R]` each, planar), as [`AnimNet::forward`] gives
    /// them, computed on the calling thread.
    pub fn predict(&self, inputs: &[AnimInput<'_>]) -> Result<Vec<Vec<f32>>> {
        let x = self.input(inputs)?;
        let mut y = conv_norm_relu(&self.stem, &self.stem_norm, &x);
        let mut skips = Vec::with_capacity(self.down.len());
        for d in &self.down {
            let mut a = conv_norm_relu(&d.conv1, &d.norm1, &y);
            a = d.conv2.forward(&a);
            if let Some(n) = &d.norm2 {
                n.forward(&mut a, false);
            }
            a.add_relu(&d.skip.forward(&y));
            skips.push(std::mem::replace(&mut y, a));
        }
        for u in &self.up {
            let skip = skips.pop().expect("one skip a level");
            y = u.conv.forward(&y, &skip);
            match &u.norm {
                Some(n) => n.forward(&mut y, true),
                None => y.relu(),
            }
        }
        let mut out = self.head.forward(&y);
        if let Some(align) = self.up_out {
            out = out.up2_bilinear(align);
        }
        let plane = self.res * self.res;
        Ok(inputs
            .iter()
            .zip(out.data.chunks_exact(plane * SHIFT_CHANNELS))
            .map(|(input, image)| {
                let mut map = vec![0.0; SHIFT_CHANNELS * plane];
                for (p, px) in image.chunks_exact(SHIFT_CHANNELS).enumerate() {
                    for (c, v) in px.iter().enumerate() {
                        map[c * plane + p] = *v;
                    }
                }
                if self.residual {
                    for (m, s) in map.iter_mut().zip(input.skinned) {
                        *m += s;
                    }
                }
                map
            })
            .collect())
    }

    /// The batch's inputs, interleaved channels last: rest map, body, then skinned shifts.
    fn input(&self, inputs: &[AnimInput<'_>]) -> Result<Nhwc> {
        let plane = self.res * self.res;
        let skinned = if self.residual { SHIFT_CHANNELS } else { 0 };
        let c = self.garment_channels + self.body_channels + skinned;
        let mut x = Nhwc::zeros(inputs.len(), self.res, self.res, c);
        for (i, input) in inputs.iter().enumerate() {
            let parts = [
                (input.rest, self.garment_channels, "rest map"),
                (input.body, self.body_channels, "body input"),
                (input.skinned, skinned, "skinned map"),
            ];
            let mut first = 0;
            for (values, channels, what) in parts {
                if channels == 0 {
                    continue;
                }
                if values.len() != channels * plane {
                    return Err(NetError::Input(format!(
                        "AnimNet input {i}: its {what} has {} values, not {channels} channels \
                         at {}²",
                        values.len(),
                        self.res
                    )));
                }
                let image = &mut x.data[i * plane * c..(i + 1) * plane * c];
                for k in 0..channels {
                    let src = &values[k * plane..(k + 1) * plane];
                    for (p, v) in src.iter().enumerate() {
                        image[p * c + first + k] = *v;
                    }
                }
                first += channels;
            }
        }
        Ok(x)
    }

    /// Multiply-adds ×2 of the convolutions for one sample, as computed here (the decoder's
    /// up-sampled channels at their own resolution: fewer than [`AnimNetConfig::flops`]).
    pub fn flops(&self) -> f64 {
        let top = self.res / if self.up_out.is_some() { 2 } else { 1 };
        let px = |side: usize| (side * side) as f64;
        let mut f = self.stem.flops_a_pixel() * px(top) + self.head.flops_a_pixel() * px(top);
        let mut side = top;
        for d in &self.down {
            side /= 2;
            f += (d.conv1.flops_a_pixel() + d.conv2.flops_a_pixel() + d.skip.flops_a_pixel())
                * px(side);
        }
        for u in &self.up {
            side *= 2;
            f += u.conv.flops_a_pixel() * px(side);
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::animnet_train::stack_inputs;
    use burn::module::{Module, Param};
    use burn::prelude::*;
    use burn::tensor::Distribution;

    fn random(n: usize, seed: u64) -> Vec<f32> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
            })
            .collect()
    }

    /// Gives every parameter random values: a fresh residual net has a zero head, which
    /// would hide every difference.
    fn randomised(net: AnimNet, device: &Device) -> AnimNet {
        struct Fill<'d>(&'d Device);
        impl burn::module::ModuleMapper for Fill<'_> {
            fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
                let shape = p.val().shape();
                p.map(|_| Tensor::random(shape, Distribution::Uniform(-0.3, 0.3), self.0))
            }
        }
        net.map(&mut Fill(device))
    }

    #[test]
    fn the_cpu_kernels_compute_what_burn_computes() {
        let device = Device::flex();
        for stride in [1, 2] {
            let cfg = AnimNetConfig::new(2)
                .with_res(16)
                .with_stem(8)
                .with_widths(vec![8, 16])
                .with_stem_stride(stride)
                .with_positions(true);
            let net = randomised(cfg.init(&device), &device);
            let cpu = AnimNetCpu::new(&net, &cfg).expect("kernels of a plain AnimNet");
            let plane = 16 * 16;
            let data: Vec<[Vec<f32>; 3]> = (0..3)
                .map(|i| {
                    [
                        random(2 * plane, 3 * i),
                        random(cfg.body_channels() * plane, 3 * i + 1),
                        random(3 * plane, 3 * i + 2),
                    ]
                })
                .collect();
            let inputs: Vec<AnimInput<'_>> = data
                .iter()
                .map(|[r, b, s]| AnimInput {
                    rest: r,
                    body: b,
                    skinned: s,
                })
                .collect();
            let (r, b, s) = stack_inputs(&inputs, 16, &device).expect("stacked");
            let burn: Vec<f32> = net.forward(r, b, s).into_data().try_to_vec().expect("f32");
            let ours: Vec<f32> = cpu.predict(&inputs).expect("run").concat();
            assert_eq!(burn.len(), ours.len());
            let worst = burn
                .iter()
                .zip(&ours)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f32::max);
            let scale = burn.iter().map(|v| v.abs()).fold(0.0, f32::max);
            assert!(scale > 0.1, "a network that does something: {scale}");
            assert!(
                worst < 1e-4 * scale.max(1.0),
                "stride {stride}: {worst} of {scale}"
            );
            // The decoder's up-sampled channels cost 16 multiply-adds a pixel, not 36.
            assert!(cpu.flops() < 0.8 * cfg.flops() && cpu.flops() > 0.4 * cfg.flops());
        }
    }

    #[test]
    fn inputs_of_the_wrong_size_are_refused_by_name() {
        let device = Device::flex();
        let cfg = AnimNetConfig::new(2).with_res(16).with_widths(vec![8, 16]);
        let cpu = AnimNetCpu::new(&cfg.init(&device), &cfg).expect("kernels");
        let (r, b, s) = (vec![0.0; 2 * 256], vec![0.0; 3 * 255], vec![0.0; 3 * 256]);
        let input = AnimInput {
            rest: &r,
            body: &b,
            skinned: &s,
        };
        let e = cpu.predict(&[input]).expect_err("a short body input");
        assert!(e.to_string().contains("body input"), "{e}");
    }
}
