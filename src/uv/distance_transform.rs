//! Exact Euclidean distance transforms in linear time (Felzenszwalb and Huttenlocher 2012,
//! "Distance Transforms of Sampled Functions"), and the paper's bi-distance transform of a
//! garment mask, T(M) = DT(M) − DT(1 − M), with the truncated and cosine variants of its
//! ablation (Sec. 10). Distances are in texels.

/// Squared distance of a 1-D sampled function's lower envelope of parabolas:
/// `out[q] = min_p (q − p)² + f[p]`. `v` (n) and `z` (n + 1) are scratch buffers.
fn edt_1d(f: &[f32], out: &mut [f32], v: &mut [usize], z: &mut [f32]) {
    let n = f.len();
    let Some(first) = f.iter().position(|x| x.is_finite()) else {
        out.iter_mut().for_each(|o| *o = f32::INFINITY);
        return;
    };
    let mut k = 0usize;
    v[0] = first;
    z[0] = f32::NEG_INFINITY;
    z[1] = f32::INFINITY;
    for q in first + 1..n {
        let fq = f[q];
        if !fq.is_finite() {
            continue;
        }
        let qf = q as f32;
        loop {
            let p = v[k];
            let pf = p as f32;
            let s = ((fq + qf * qf) - (f[p] + pf * pf)) / (2.0 * (qf - pf));
            // z[0] is -inf, so k never goes below 0 here.
            if s <= z[k] {
                k -= 1;
                continue;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f32::INFINITY;
            break;
        }
    }
    let mut k = 0usize;
    for (q, o) in out.iter_mut().enumerate() {
        let qf = q as f32;
        while z[k + 1] < qf {
            k += 1;
        }
        let d = qf - v[k] as f32;
        *o = d * d + f[v[k]];
    }
}

/// Squared Euclidean distance from every texel to the nearest texel where `feature` is true
/// (zero on feature texels; infinite everywhere when there is none). `w * h` texels, row-major.
pub fn squared_distance_to(feature: &[bool], w: usize, h: usize) -> Vec<f32> {
    assert_eq!(feature.len(), w * h, "mask size");
    // Columns: for a binary image the 1-D transform is the squared distance to the nearest
    // feature in the column, two linear scans (Meijster et al. 2000, phase 1).
    let mut grid = vec![f32::INFINITY; w * h];
    let mut last = vec![usize::MAX; w];
    for y in 0..h {
        for x in 0..w {
            if feature[y * w + x] {
                last[x] = y;
            }
            if last[x] != usize::MAX {
                let d = (y - last[x]) as f32;
                grid[y * w + x] = d * d;
            }
        }
    }
    last.iter_mut().for_each(|l| *l = usize::MAX);
    for y in (0..h).rev() {
        for x in 0..w {
            if feature[y * w + x] {
                last[x] = y;
            }
            if last[x] != usize::MAX {
                let d = (last[x] - y) as f32;
                let g = &mut grid[y * w + x];
                *g = g.min(d * d);
            }
        }
    }
    // Rows: the lower envelope of parabolas (Felzenszwalb and Huttenlocher).
    let (mut v, mut z) = (vec![0usize; w], vec![0f32; w + 1]);
    let mut row_out = vec![0f32; w];
    for y in 0..h {
        edt_1d(&grid[y * w..(y + 1) * w], &mut row_out, &mut v, &mut z);
        grid[y * w..(y + 1) * w].copy_from_slice(&row_out);
    }
    grid
}

/// DT(M): distance from each texel of the mask to the nearest texel outside it (0 outside).
/// A mask that covers the whole image has no outside; its distances are capped at `w + h`.
pub fn distance_transform(mask: &[bool], w: usize, h: usize) -> Vec<f32> {
    let outside: Vec<bool> = mask.iter().map(|&m| !m).collect();
    let cap = (w + h) as f32;
    squared_distance_to(&outside, w, h)
        .into_iter()
        .map(|d| d.sqrt().min(cap))
        .collect()
}

/// The bi-distance transform T(M) = DT(M) − DT(1 − M): positive inside the mask, negative
/// outside, so that `T > 0` gives the mask back and interpolating T moves its boundary smoothly.
pub fn bi_distance_transform(mask: &[bool], w: usize, h: usize) -> Vec<f32> {
    let inside = distance_transform(mask, w, h);
    let inverse: Vec<bool> = mask.iter().map(|&m| !m).collect();
    let outside = distance_transform(&inverse, w, h);
    inside.iter().zip(&outside).map(|(a, b)| a - b).collect()
}

/// How a mask is encoded for the networks (the paper's ablation compares these).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum MaskEncoding {
    /// T(M) in texels divided by the resolution.
    #[default]
    BiDistance,
    /// T(M) clamped to ±`tau` texels, divided by `tau`.
    Truncated {
        /// Truncation distance, texels.
        tau: f32,
    },
    /// `sin(π/2 · clamp(T / tau, −1, 1))`: smooth, bounded, the same sign as T.
    Cosine {
        /// Distance at which the encoding saturates, texels.
        tau: f32,
    },
    /// The binary mask itself as ±1 (the paper's ablation without a transform).
    Binary,
}

impl MaskEncoding {
    /// Encodes a bi-distance map of an `res`-wide image. Every variant keeps the sign of T, so
    /// [`decode_mask`] thresholds any of them at zero.
    pub fn encode(self, t: &[f32], res: usize) -> Vec<f32> {
        match self {
            MaskEncoding::BiDistance => t.iter().map(|x| x / res as f32).collect(),
            MaskEncoding::Truncated { tau } => t.iter().map(|x| x.clamp(-tau, tau) / tau).collect(),
            MaskEncoding::Cosine { tau } => t
                .iter()
                .map(|x| (std::f32::consts::FRAC_PI_2 * (x / tau).clamp(-1.0, 1.0)).sin())
                .collect(),
            MaskEncoding::Binary => t
                .iter()
                .map(|&x| if x > 0.0 { 1.0 } else { -1.0 })
                .collect(),
        }
    }

    /// Texels back from an encoded value: exact for [`MaskEncoding::BiDistance`], and within
    /// the saturation band for the bounded encodings (their sign, and so the mask, is exact).
    pub fn decode_texels(self, encoded: &[f32], res: usize) -> Vec<f32> {
        match self {
            MaskEncoding::BiDistance => encoded.iter().map(|x| x * res as f32).collect(),
            MaskEncoding::Truncated { tau } => {
                encoded.iter().map(|x| x.clamp(-1.0, 1.0) * tau).collect()
            }
            MaskEncoding::Cosine { tau } => encoded
                .iter()
                .map(|x| x.clamp(-1.0, 1.0).asin() / std::f32::consts::FRAC_PI_2 * tau)
                .collect(),
            MaskEncoding::Binary => encoded.to_vec(),
        }
    }

    /// The name used on command lines and in run configs.
    pub fn name(self) -> &'static str {
        match self {
            MaskEncoding::BiDistance => "bidistance",
            MaskEncoding::Truncated { .. } => "truncated",
            MaskEncoding::Cosine { .. } => "cosine",
            MaskEncoding::Binary => "binary",
        }
    }

    /// Parses `bidistance`, `truncated`, `cosine` or `binary` (the bounded ones saturate at
    /// `tau` texels).
    pub fn parse(name: &str, tau: f32) -> crate::Result<Self> {
        match name {
            "bidistance" => Ok(MaskEncoding::BiDistance),
            "truncated" => Ok(MaskEncoding::Truncated { tau }),
            "cosine" => Ok(MaskEncoding::Cosine { tau }),
            "binary" => Ok(MaskEncoding::Binary),
            _ => Err(crate::Error::InvalidArgument(format!(
                "mask encoding `{name}`: use bidistance, truncated, cosine or binary"
            ))),
        }
    }
}

/// The mask an encoded T map stands for: `T > 0`.
pub fn decode_mask(encoded: &[f32]) -> Vec<bool> {
    encoded.iter().map(|&t| t > 0.0).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn brute(mask: &[bool], w: usize, h: usize) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                if !mask[i] {
                    return 0.0;
                }
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                (0..w * h)
                    .filter(|&j| !mask[j])
                    .map(|j| ((x - (j % w) as f32).powi(2) + (y - (j / w) as f32).powi(2)).sqrt())
                    .fold((w + h) as f32, f32::min)
            })
            .collect()
    }

    #[test]
    fn matches_brute_force_on_random_masks() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for trial in 0..40 {
            let (w, h) = (rng.random_range(1..24), rng.random_range(1..24));
            let density = rng.random_range(0.05..0.98);
            let mask: Vec<bool> = (0..w * h).map(|_| rng.random_bool(density)).collect();
            let fast = distance_transform(&mask, w, h);
            let slow = brute(&mask, w, h);
            for (i, (a, b)) in fast.iter().zip(&slow).enumerate() {
                assert!(
                    (a - b).abs() < 1e-4,
                    "trial {trial} ({w}x{h}) texel {i}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn bi_distance_is_signed_and_decodes_back() {
        let (w, h) = (16, 12);
        let mask: Vec<bool> = (0..w * h)
            .map(|i| (3..10).contains(&(i % w)) && (2..8).contains(&(i / w)))
            .collect();
        let t = bi_distance_transform(&mask, w, h);
        for enc in [
            MaskEncoding::BiDistance,
            MaskEncoding::Truncated { tau: 3.0 },
            MaskEncoding::Cosine { tau: 4.0 },
            MaskEncoding::Binary,
        ] {
            let encoded = enc.encode(&t, w);
            assert_eq!(decode_mask(&encoded), mask, "{enc:?}");
            assert_eq!(
                decode_mask(&enc.decode_texels(&encoded, w)),
                mask,
                "{enc:?}"
            );
            assert_eq!(
                MaskEncoding::parse(enc.name(), 3.0).unwrap().name(),
                enc.name()
            );
        }
        // The unbounded encoding inverts exactly; the bounded ones inside their band.
        let back =
            MaskEncoding::BiDistance.decode_texels(&MaskEncoding::BiDistance.encode(&t, w), w);
        assert!(back.iter().zip(&t).all(|(a, b)| (a - b).abs() < 1e-5));
        let cos = MaskEncoding::Cosine { tau: 4.0 };
        let back = cos.decode_texels(&cos.encode(&t, w), w);
        for (a, b) in back.iter().zip(&t) {
            if b.abs() < 3.9 {
                assert!((a - b).abs() < 1e-3, "{a} vs {b}");
            }
        }
        // Centre of the 7x6 box is 3 texels from its outside; a far corner is sqrt(9+4) outside.
        assert_eq!(t[5 * w + 6], 3.0);
        assert!((t[0] + 13f32.sqrt()).abs() < 1e-5);
    }

    #[test]
    fn empty_and_full_masks() {
        let full = vec![true; 20];
        assert!(distance_transform(&full, 5, 4).iter().all(|&d| d == 9.0));
        let empty = vec![false; 20];
        assert!(distance_transform(&empty, 5, 4).iter().all(|&d| d == 0.0));
        assert!(
            bi_distance_transform(&empty, 5, 4)
                .iter()
                .all(|&d| d == -9.0)
        );
    }
}
