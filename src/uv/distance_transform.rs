//! Exact Euclidean distance transforms in linear time (Felzenszwalb and Huttenlocher 2012,
//! "Distance Transforms of Sampled Functions"), and the paper's bi-distance transform of a
//! garment mask, T(M) = DT(M) − DT(1 − M), with the truncated and cosine variants of its
//! ablation (Sec. 10). Distances are in texels.

/// Squared distance of a 1-D sampled function's lower envelope of parabolas:
/// `out[q] = min_p (q − p)² + f[p]`. `v` and `z` are scratch buffers.
fn edt_1d(f: &[f32], out: &mut [f32], v: &mut Vec<usize>, z: &mut Vec<f32>) {
    let n = f.len();
    v.clear();
    z.clear();
    let mut k = 0usize;
    v.push(0);
    z.push(f32::NEG_INFINITY);
    z.push(f32::INFINITY);
    for q in 1..n {
        if f[q] == f32::INFINITY {
            continue;
        }
        if f[v[0]] == f32::INFINITY {
            v[0] = q;
            continue;
        }
        loop {
            let p = v[k];
            let s =
                ((f[q] + (q * q) as f32) - (f[p] + (p * p) as f32)) / (2.0 * (q as f32 - p as f32));
            if s <= z[k] && k > 0 {
                k -= 1;
                v.truncate(k + 1);
                z.truncate(k + 2);
                continue;
            }
            if s <= z[k] {
                // k == 0: the new parabola dominates everything so far.
                v[0] = q;
                z.truncate(2);
                z[1] = f32::INFINITY;
                break;
            }
            k += 1;
            v.push(q);
            z.truncate(k);
            z.push(s);
            z.push(f32::INFINITY);
            break;
        }
    }
    if f[v[0]] == f32::INFINITY {
        out.iter_mut().for_each(|o| *o = f32::INFINITY);
        return;
    }
    let mut k = 0usize;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f32 {
            k += 1;
        }
        let d = q as f32 - v[k] as f32;
        *o = d * d + f[v[k]];
    }
}

/// Squared Euclidean distance from every texel to the nearest texel where `feature` is true
/// (zero on feature texels; infinite everywhere when there is none). `w * h` texels, row-major.
pub fn squared_distance_to(feature: &[bool], w: usize, h: usize) -> Vec<f32> {
    assert_eq!(feature.len(), w * h, "mask size");
    let mut grid: Vec<f32> = feature
        .iter()
        .map(|&f| if f { 0.0 } else { f32::INFINITY })
        .collect();
    let (mut v, mut z) = (Vec::new(), Vec::new());
    let mut col = vec![0f32; h];
    let mut col_out = vec![0f32; h];
    for x in 0..w {
        for y in 0..h {
            col[y] = grid[y * w + x];
        }
        edt_1d(&col, &mut col_out, &mut v, &mut z);
        for y in 0..h {
            grid[y * w + x] = col_out[y];
        }
    }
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
        ] {
            assert_eq!(decode_mask(&enc.encode(&t, w)), mask, "{enc:?}");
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
