//! Channels-last (NHWC) tensors and the few layers AnimNet is made of, on plain slices, for
//! CPU inference without burn: a convolution is an im2col of a tile of output pixels (across
//! the whole batch) and one gemm a tile, with its weights flattened once; group norm, ReLU,
//! the residual add and the ×2 up-samplings are single passes in place or into one buffer.
//!
//! Why by hand: burn-flex's `conv2d` flattens its weights again, converts the input to NHWC
//! and back and builds its im2col buffer per sample on every call; for AnimNet's small layers
//! that costs about as much as the arithmetic (BENCHMARKS.md, "what bounds the decode").

use burn::nn::conv::Conv2d;
use burn::nn::{GroupNorm, PaddingConfig2d};

/// A batch of images, channels last: value `(b, y, x, c)` at `((b * h + y) * w + x) * c`.
#[derive(Clone, Debug, PartialEq)]
pub struct Nhwc {
    /// Images in the batch.
    pub n: usize,
    /// Rows.
    pub h: usize,
    /// Columns.
    pub w: usize,
    /// Channels.
    pub c: usize,
    /// `n * h * w * c` values.
    pub data: Vec<f32>,
}

impl Nhwc {
    /// A batch of zeros.
    pub fn zeros(n: usize, h: usize, w: usize, c: usize) -> Self {
        Nhwc {
            n,
            h,
            w,
            c,
            data: vec![0.0; n * h * w * c],
        }
    }

    /// Pixels in the batch.
    pub fn pixels(&self) -> usize {
        self.n * self.h * self.w
    }

    /// Sets every value below zero to zero.
    pub fn relu(&mut self) {
        for v in &mut self.data {
            *v = v.max(0.0);
        }
    }

    /// `relu(self + other)`, in place; the shapes must agree.
    pub fn add_relu(&mut self, other: &Nhwc) {
        assert_eq!(self.data.len(), other.data.len(), "add of unequal shapes");
        for (a, b) in self.data.iter_mut().zip(&other.data) {
            *a = (*a + b).max(0.0);
        }
    }

    /// Nearest ×2 up-sampling of `self`, concatenated along channels with `skip` (which is
    /// twice the size): `[n, 2h, 2w, c + skip.c]`, as burn's nearest interpolation then `cat`.
    pub fn up2_cat(&self, skip: &Nhwc) -> Nhwc {
        assert!(
            skip.n == self.n && skip.h == 2 * self.h && skip.w == 2 * self.w,
            "skip of the wrong size"
        );
        let c = self.c + skip.c;
        let mut out = Nhwc::zeros(self.n, skip.h, skip.w, c);
        for (p, dst) in out.data.chunks_exact_mut(c).enumerate() {
            let (b, y, x) = (p / (skip.h * skip.w), (p / skip.w) % skip.h, p % skip.w);
            let src = ((b * self.h + y / 2) * self.w + x / 2) * self.c;
            dst[..self.c].copy_from_slice(&self.data[src..src + self.c]);
            dst[self.c..].copy_from_slice(&skip.data[p * skip.c..(p + 1) * skip.c]);
        }
        out
    }

    /// Bilinear ×2 up-sampling, as burn's with `align_corners` (input and output corners
    /// coincide) or without it (half-pixel centres).
    pub fn up2_bilinear(&self, align_corners: bool) -> Nhwc {
        let (oh, ow) = (2 * self.h, 2 * self.w);
        let ys = bilinear_taps(self.h, oh, align_corners);
        let xs = bilinear_taps(self.w, ow, align_corners);
        let mut out = Nhwc::zeros(self.n, oh, ow, self.c);
        let c = self.c;
        for b in 0..self.n {
            for (oy, &(y0, y1, ty)) in ys.iter().enumerate() {
                for (ox, &(x0, x1, tx)) in xs.iter().enumerate() {
                    let at = |y: usize, x: usize| ((b * self.h + y) * self.w + x) * c;
                    let (a, bb, cc, d) = (at(y0, x0), at(y0, x1), at(y1, x0), at(y1, x1));
                    let o = ((b * oh + oy) * ow + ox) * c;
                    for k in 0..c {
                        out.data[o + k] = self.data[a + k] * (1.0 - tx) * (1.0 - ty)
                            + self.data[bb + k] * tx * (1.0 - ty)
                            + self.data[cc + k] * (1.0 - tx) * ty
                            + self.data[d + k] * tx * ty;
                    }
                }
            }
        }
        out
    }
}

/// For each output coordinate: the two input coordinates it blends and the second's weight
/// (burn-flex's `coord_ratio` and `map_coord`).
fn bilinear_taps(input: usize, output: usize, align_corners: bool) -> Vec<(usize, usize, f32)> {
    let ratio = if align_corners {
        (input as f64 - 1.0) / (output.max(1) - 1).max(1) as f64
    } else {
        input as f64 / output as f64
    };
    (0..output)
        .map(|o| {
            let at = if align_corners {
                o as f64 * ratio
            } else {
                (o as f64 + 0.5) * ratio - 0.5
            };
            let lo = at.floor().max(0.0) as usize;
            let hi = (lo + 1).min(input - 1);
            (lo, hi, (at - lo as f64).max(0.0) as f32)
        })
        .collect()
}

/// A 2-D convolution with its weights flattened for the gemm: row `(ky * k + kx) * cin + ci`,
/// column `co`. Output pixel `(y, x)` reads input rows from `y * stride - pad[0]` and columns
/// from `x * stride - pad[1]`.
#[derive(Clone, Debug)]
pub struct Conv {
    pub(crate) weights: Vec<f32>,
    pub(crate) bias: Vec<f32>,
    pub(crate) cin: usize,
    pub(crate) cout: usize,
    pub(crate) k: usize,
    pub(crate) stride: usize,
    pub(crate) pad: [usize; 2],
}

/// Values of one im2col tile: about 256 KB, so a tile and the weights stay in L2.
pub(crate) const TILE_VALUES: usize = 64 * 1024;

impl Conv {
    /// The convolution of a burn layer; an error for what the kernels here do not do
    /// (groups, dilation, unequal strides, kernels or paddings).
    pub fn from_burn(conv: &Conv2d) -> Result<Self, String> {
        let [cout, cin, kh, kw] = conv.weight.val().dims();
        let pad = match conv.padding {
            PaddingConfig2d::Valid => 0,
            PaddingConfig2d::Explicit(a, b, c, d) if a == b && b == c && c == d => a,
            ref p => return Err(format!("padding {p:?}")),
        };
        if conv.groups != 1
            || conv.dilation != [1, 1]
            || kh != kw
            || conv.stride[0] != conv.stride[1]
        {
            return Err(format!(
                "a {kh}×{kw} convolution with groups {}, dilation {:?}, stride {:?}",
                conv.groups, conv.dilation, conv.stride
            ));
        }
        let w = values(conv.weight.val().into_data())?;
        let mut weights = vec![0.0; w.len()];
        for co in 0..cout {
            for ci in 0..cin {
                for ky in 0..kh {
                    for kx in 0..kw {
                        weights[((ky * kw + kx) * cin + ci) * cout + co] =
                            w[((co * cin + ci) * kh + ky) * kw + kx];
                    }
                }
            }
        }
        let bias = match &conv.bias {
            Some(b) => values(b.val().into_data())?,
            None => vec![0.0; cout],
        };
        Ok(Conv {
            weights,
            bias,
            cin,
            cout,
            k: kh,
            stride: conv.stride[0],
            pad: [pad, pad],
        })
    }

    /// Output channels.
    pub fn cout(&self) -> usize {
        self.cout
    }

    /// Multiply-adds ×2 of one output pixel.
    pub fn flops_a_pixel(&self) -> f64 {
        2.0 * (self.k * self.k * self.cin * self.cout) as f64
    }

    /// The convolution of `x` (`[n, h, w, cin]`), on the calling thread.
    pub fn forward(&self, x: &Nhwc) -> Nhwc {
        self.forward_in_tiles(x, TILE_VALUES)
    }

    /// [`Self::forward`] with im2col tiles of about `tile_values` values.
    fn forward_in_tiles(&self, x: &Nhwc, tile_values: usize) -> Nhwc {
        let oh = (x.h + 2 * self.pad[0] - self.k) / self.stride + 1;
        let ow = (x.w + 2 * self.pad[1] - self.k) / self.stride + 1;
        self.forward_sized(x, oh, ow, tile_values)
    }

    /// The convolution's `oh × ow` output pixels, from im2col tiles of about `tile_values`.
    pub(crate) fn forward_sized(&self, x: &Nhwc, oh: usize, ow: usize, tile_values: usize) -> Nhwc {
        assert_eq!(x.c, self.cin, "convolution input channels");
        let mut out = Nhwc::zeros(x.n, oh, ow, self.cout);
        for row in out.data.chunks_exact_mut(self.cout) {
            row.copy_from_slice(&self.bias);
        }
        let depth = self.k * self.k * self.cin;
        let rows = out.pixels();
        if self.k == 1 && self.stride == 1 && self.pad == [0, 0] && (oh, ow) == (x.h, x.w) {
            gemm_add(
                &mut out.data,
                &x.data,
                &self.weights,
                rows,
                depth,
                self.cout,
            );
            return out;
        }
        let tile = (tile_values / depth).clamp(16, rows.max(16));
        let mut col = vec![0.0; tile * depth];
        for start in (0..rows).step_by(tile) {
            let n = tile.min(rows - start);
            for (r, dst) in col.chunks_exact_mut(depth).take(n).enumerate() {
                self.gather(x, start + r, oh, ow, dst);
            }
            gemm_add(
                &mut out.data[start * self.cout..(start + n) * self.cout],
                &col[..n * depth],
                &self.weights,
                n,
                depth,
                self.cout,
            );
        }
        out
    }

    /// The input patch of output pixel `p`, zero outside the image, into `dst` (`depth` long).
    fn gather(&self, x: &Nhwc, p: usize, oh: usize, ow: usize, dst: &mut [f32]) {
        let (b, oy, ox) = (p / (oh * ow), (p / ow) % oh, p % ow);
        let c = self.cin;
        for ky in 0..self.k {
            let iy = (oy * self.stride + ky) as isize - self.pad[0] as isize;
            let row = &mut dst[ky * self.k * c..(ky + 1) * self.k * c];
            if iy < 0 || iy >= x.h as isize {
                row.fill(0.0);
                continue;
            }
            for kx in 0..self.k {
                let ix = (ox * self.stride + kx) as isize - self.pad[1] as isize;
                let to = &mut row[kx * c..(kx + 1) * c];
                if ix < 0 || ix >= x.w as isize {
                    to.fill(0.0);
                } else {
                    let from = ((b * x.h + iy as usize) * x.w + ix as usize) * c;
                    to.copy_from_slice(&x.data[from..from + c]);
                }
            }
        }
    }
}

/// `dst[m, n] += lhs[m, k] · rhs[k, n]`, all row-major and contiguous, on the calling thread.
fn gemm_add(dst: &mut [f32], lhs: &[f32], rhs: &[f32], m: usize, k: usize, n: usize) {
    assert!(
        dst.len() == m * n && lhs.len() == m * k && rhs.len() == k * n,
        "gemm of {m}×{k} by {k}×{n} into {} values",
        dst.len()
    );
    if m == 0 || n == 0 {
        return;
    }
    // SAFETY: the lengths checked above cover every index the strides below reach
    // (row-major: row stride = columns, column stride 1), and `dst` is borrowed mutably, so it
    // aliases neither input.
    #[allow(unsafe_code)]
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            true,
            lhs.as_ptr(),
            1,
            k as isize,
            rhs.as_ptr(),
            1,
            n as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// A group norm's groups and affine parameters.
#[derive(Clone, Debug)]
pub struct Norm {
    groups: usize,
    gamma: Vec<f32>,
    beta: Vec<f32>,
    epsilon: f64,
}

impl Norm {
    /// The norm of a burn layer.
    pub fn from_burn(norm: &GroupNorm) -> Result<Self, String> {
        let c = norm.num_channels;
        let (gamma, beta) = match (&norm.gamma, &norm.beta) {
            (Some(g), Some(b)) if norm.affine => {
                (values(g.val().into_data())?, values(b.val().into_data())?)
            }
            _ => (vec![1.0; c], vec![0.0; c]),
        };
        if norm.num_groups == 0 || !c.is_multiple_of(norm.num_groups) || gamma.len() != c {
            return Err(format!(
                "a group norm of {} groups over {c} channels",
                norm.num_groups
            ));
        }
        Ok(Norm {
            groups: norm.num_groups,
            gamma,
            beta,
            epsilon: norm.epsilon,
        })
    }

    /// Normalises `x` in place, each image's groups of channels to zero mean and unit
    /// variance (population, `epsilon` inside the root), then scales and shifts each channel;
    /// then ReLU when `relu`.
    pub fn forward(&self, x: &mut Nhwc, relu: bool) {
        assert_eq!(x.c, self.gamma.len(), "group norm channels");
        let (c, per) = (x.c, x.c / self.groups);
        let image = x.h * x.w * c;
        let count = (x.h * x.w * per) as f64;
        let mut scale = vec![0.0f32; c];
        let mut shift = vec![0.0f32; c];
        for img in x.data.chunks_exact_mut(image) {
            let mut sum = vec![0.0f64; c];
            let mut sq = vec![0.0f64; c];
            for px in img.chunks_exact(c) {
                for ((s, q), &v) in sum.iter_mut().zip(&mut sq).zip(px) {
                    *s += v as f64;
                    *q += (v as f64) * (v as f64);
                }
            }
            for g in 0..self.groups {
                let ch = g * per..(g + 1) * per;
                let mean = sum[ch.clone()].iter().sum::<f64>() / count;
                let var = (sq[ch.clone()].iter().sum::<f64>() / count - mean * mean).max(0.0);
                let inv = 1.0 / (var + self.epsilon).sqrt();
                for k in ch {
                    scale[k] = (inv * self.gamma[k] as f64) as f32;
                    shift[k] = (self.beta[k] as f64 - mean * inv * self.gamma[k] as f64) as f32;
                }
            }
            for px in img.chunks_exact_mut(c) {
                for ((v, a), b) in px.iter_mut().zip(&scale).zip(&shift) {
                    let y = *v * a + b;
                    *v = if relu { y.max(0.0) } else { y };
                }
            }
        }
    }
}

/// A tensor's values as f32.
fn values(data: burn::tensor::TensorData) -> Result<Vec<f32>, String> {
    data.convert::<f32>()
        .try_into_vec::<f32>()
        .map_err(|e| format!("{e:?}"))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use burn::nn::conv::Conv2dConfig;
    use burn::prelude::Device;

    pub(crate) fn ramp(n: usize, h: usize, w: usize, c: usize) -> Nhwc {
        let mut x = Nhwc::zeros(n, h, w, c);
        for (i, v) in x.data.iter_mut().enumerate() {
            *v = ((i * 7919) % 101) as f32 / 50.0 - 1.0;
        }
        x
    }

    /// The convolution by its definition, one output value at a time.
    pub(crate) fn direct(conv: &Conv, x: &Nhwc) -> Nhwc {
        let oh = (x.h + 2 * conv.pad[0] - conv.k) / conv.stride + 1;
        let ow = (x.w + 2 * conv.pad[1] - conv.k) / conv.stride + 1;
        let mut out = Nhwc::zeros(x.n, oh, ow, conv.cout);
        for b in 0..x.n {
            for oy in 0..oh {
                for ox in 0..ow {
                    for co in 0..conv.cout {
                        let mut s = conv.bias[co];
                        for ky in 0..conv.k {
                            for kx in 0..conv.k {
                                let iy = (oy * conv.stride + ky) as isize - conv.pad[0] as isize;
                                let ix = (ox * conv.stride + kx) as isize - conv.pad[1] as isize;
                                if iy < 0 || ix < 0 || iy >= x.h as isize || ix >= x.w as isize {
                                    continue;
                                }
                                for ci in 0..conv.cin {
                                    let v = x.data
                                        [((b * x.h + iy as usize) * x.w + ix as usize) * x.c + ci];
                                    s += v * conv.weights
                                        [((ky * conv.k + kx) * conv.cin + ci) * conv.cout + co];
                                }
                            }
                        }
                        out.data[((b * oh + oy) * ow + ox) * conv.cout + co] = s;
                    }
                }
            }
        }
        out
    }

    #[test]
    fn convolutions_agree_with_their_definition_across_tiles_strides_and_borders() {
        let device = Device::flex();
        for (k, stride, pad, cin, side) in [(3, 1, 1, 5, 9), (3, 2, 1, 4, 8), (1, 2, 0, 3, 6)] {
            let mut layer = Conv2dConfig::new([cin, 6], [k, k]).with_stride([stride, stride]);
            if pad == 1 {
                layer = layer.with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1));
            }
            let conv = Conv::from_burn(&layer.init(&device)).expect("a plain convolution");
            let x = ramp(3, side, side, cin);
            let b = direct(&conv, &x);
            // One tile, and tiles of 16 rows that split images and rows.
            for a in [conv.forward(&x), conv.forward_in_tiles(&x, 1)] {
                assert_eq!((a.h, a.w, a.c), (b.h, b.w, 6));
                let worst = a.data.iter().zip(&b.data).map(|(p, q)| (p - q).abs());
                assert!(worst.fold(0.0, f32::max) < 1e-5, "k {k} stride {stride}");
            }
        }
    }

    #[test]
    fn a_group_norm_centres_and_scales_each_group() {
        let mut x = ramp(2, 3, 3, 4);
        let norm = Norm {
            groups: 2,
            gamma: vec![1.0, 1.0, 2.0, 2.0],
            beta: vec![0.0, 0.0, 1.0, 1.0],
            epsilon: 0.0,
        };
        norm.forward(&mut x, false);
        for img in x.data.chunks_exact(36) {
            let group = |g: usize| -> Vec<f32> {
                img.chunks_exact(4)
                    .flat_map(|p| p[2 * g..2 * g + 2].to_vec())
                    .collect()
            };
            let (a, b) = (group(0), group(1));
            let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
            let var = |v: &[f32], m: f32| v.iter().map(|x| (x - m) * (x - m)).sum::<f32>() / 18.0;
            assert!(mean(&a).abs() < 1e-5 && (var(&a, 0.0) - 1.0).abs() < 1e-4);
            assert!((mean(&b) - 1.0).abs() < 1e-5 && (var(&b, 1.0) - 4.0).abs() < 1e-3);
        }
    }

    #[test]
    fn up_samplings_copy_and_blend_as_burn_does() {
        let mut x = Nhwc::zeros(1, 2, 2, 1);
        x.data = vec![0.0, 1.0, 2.0, 3.0];
        let skip = Nhwc {
            n: 1,
            h: 4,
            w: 4,
            c: 1,
            data: (0..16).map(|v| v as f32).collect(),
        };
        let cat = x.up2_cat(&skip);
        assert_eq!(cat.c, 2);
        assert_eq!(&cat.data[..8], &[0.0, 0.0, 0.0, 1.0, 1.0, 2.0, 1.0, 3.0]);
        // Aligned corners: 0 and 1 spread over 4 texels as 0, 1/3, 2/3, 1.
        let up = x.up2_bilinear(true);
        let row: Vec<f32> = up.data[..4].to_vec();
        for (v, e) in row.iter().zip([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]) {
            assert!((v - e).abs() < 1e-6, "{row:?}");
        }
        assert!((up.data[15] - 3.0).abs() < 1e-6);
    }
}
