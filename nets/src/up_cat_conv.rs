//! A decoder stage's convolution, "3×3 over [nearest ×2 of x, skip]", with the up-sampled part
//! done at x's own resolution.
//!
//! Nearest ×2 repeats each of x's pixels over a 2×2 block, so an output pixel of parity
//! `(py, px)` sees through the 3×3 kernel only a 2×2 window of x: kernel rows 0 | 1,2 fall on
//! x's rows y−1 | y when py = 0, rows 0,1 | 2 on y | y+1 when py = 1 (and the same for
//! columns). Summing the kernel's taps that fall on one x pixel gives four 2×2 kernels, one a
//! parity: 16 multiply-adds a low-resolution pixel and channel instead of 36, the same sums in
//! another order. The skip's channels keep the plain 3×3 convolution. AnimNet's decoder reads
//! twice as many up-sampled channels as skip channels, so this is about 40 % fewer FLOPs.

use crate::nhwc::{Conv, Nhwc, TILE_VALUES};

/// The kernel rows (or columns) of a 3×3 kernel that fall on each of the two low-resolution
/// taps of an output of the given parity.
const TAPS: [[&[usize]; 2]; 2] = [[&[0], &[1, 2]], [&[0, 1], &[2]]];

/// A 3×3, stride-1, pad-1 convolution over `[nearest ×2 of x (cx channels), skip]`.
#[derive(Clone, Debug)]
pub struct UpCatConv {
    /// One 2×2 convolution over x a parity `(py, px)`, at index `2 * py + px`.
    parity: [Conv; 4],
    /// The 3×3 convolution over the skip's channels, with the bias.
    skip: Conv,
}

impl UpCatConv {
    /// The convolution `conv` (3×3, stride 1, pad 1) whose first `cx` input channels are
    /// up-sampled.
    pub fn new(conv: &Conv, cx: usize) -> Result<Self, String> {
        if conv.k != 3 || conv.stride != 1 || conv.pad != [1, 1] || cx > conv.cin {
            return Err(format!(
                "an up-sampling stage of a {}×{} convolution, stride {}, pad {:?}, {} of {} \
                 channels up-sampled",
                conv.k, conv.k, conv.stride, conv.pad, cx, conv.cin
            ));
        }
        let (cin, co) = (conv.cin, conv.cout);
        let w = |ky: usize, kx: usize, ci: usize, o: usize| {
            conv.weights[((ky * 3 + kx) * cin + ci) * co + o]
        };
        let parity = std::array::from_fn(|i| {
            let (py, px) = (i / 2, i % 2);
            let mut weights = vec![0.0; 4 * cx * co];
            for ty in 0..2 {
                for tx in 0..2 {
                    for ci in 0..cx {
                        for o in 0..co {
                            let mut sum = 0.0;
                            for &ky in TAPS[py][ty] {
                                for &kx in TAPS[px][tx] {
                                    sum += w(ky, kx, ci, o);
                                }
                            }
                            weights[((ty * 2 + tx) * cx + ci) * co + o] = sum;
                        }
                    }
                }
            }
            Conv {
                weights,
                bias: vec![0.0; co],
                cin: cx,
                cout: co,
                k: 2,
                stride: 1,
                // Parity 0 reads x's pixels y−1 and y, parity 1 reads y and y+1.
                pad: [1 - py, 1 - px],
            }
        });
        let cs = cin - cx;
        let mut weights = vec![0.0; 9 * cs * co];
        for k in 0..9 {
            for ci in 0..cs {
                for o in 0..co {
                    weights[(k * cs + ci) * co + o] = w(k / 3, k % 3, cx + ci, o);
                }
            }
        }
        let skip = Conv {
            weights,
            bias: conv.bias.clone(),
            cin: cs,
            cout: co,
            k: 3,
            stride: 1,
            pad: [1, 1],
        };
        Ok(UpCatConv { parity, skip })
    }

    /// The convolution of `[nearest ×2 of x, skip]`: `[n, 2h, 2w, cout]`.
    pub fn forward(&self, x: &Nhwc, skip: &Nhwc) -> Nhwc {
        assert!(
            skip.n == x.n && skip.h == 2 * x.h && skip.w == 2 * x.w,
            "skip of the wrong size"
        );
        let mut out = self.skip.forward(skip);
        let co = out.c;
        for (i, conv) in self.parity.iter().enumerate() {
            let (py, px) = (i / 2, i % 2);
            let part = conv.forward_sized(x, x.h, x.w, TILE_VALUES);
            for (p, values) in part.data.chunks_exact(co).enumerate() {
                let (b, y, xx) = (p / (x.h * x.w), (p / x.w) % x.h, p % x.w);
                let o = ((b * out.h + 2 * y + py) * out.w + 2 * xx + px) * co;
                for (d, v) in out.data[o..o + co].iter_mut().zip(values) {
                    *d += v;
                }
            }
        }
        out
    }

    /// Output channels.
    pub fn cout(&self) -> usize {
        self.skip.cout
    }

    /// Multiply-adds ×2 of one output pixel, on average over the parities.
    pub fn flops_a_pixel(&self) -> f64 {
        self.skip.flops_a_pixel() + self.parity[0].flops_a_pixel() / 4.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nhwc::tests::{direct, ramp};

    #[test]
    fn it_is_the_convolution_of_the_up_sampled_concatenation() {
        let (cx, cs, co) = (3, 2, 4);
        let cin = cx + cs;
        let conv = Conv {
            weights: (0..9 * cin * co)
                .map(|i| ((i * 37) % 17) as f32 / 8.0 - 1.0)
                .collect(),
            bias: vec![0.5, -0.25, 0.0, 1.0],
            cin,
            cout: co,
            k: 3,
            stride: 1,
            pad: [1, 1],
        };
        let x = ramp(2, 3, 4, cx);
        let mut skip = ramp(2, 6, 8, cs);
        for v in &mut skip.data {
            *v = -*v * 0.5;
        }
        let expected = direct(&conv, &x.up2_cat(&skip));
        let got = UpCatConv::new(&conv, cx)
            .expect("a 3×3 stage")
            .forward(&x, &skip);
        assert_eq!((got.n, got.h, got.w, got.c), (2, 6, 8, co));
        let worst = got
            .data
            .iter()
            .zip(&expected.data)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(worst < 1e-5, "{worst}");
    }
}
