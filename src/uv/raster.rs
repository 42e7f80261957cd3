//! Rasterizing triangles in UV space into a plan: for every texel, the triangle and barycentric
//! weights to interpolate vertex attributes with. The layout never changes, so the plan is
//! built once per resolution and every pose only gathers.
//!
//! Texel (x, y) has its centre at square UV ((x + 0.5) / R, 1 - (y + 0.5) / R): row 0 is the
//! top of the image, v = 1. Texels past the chart's border (up to `dilate` rings) take the
//! nearest covered texel's triangle with barycentrics extrapolated to their own centre, so
//! values continue smoothly across the border and bilinear reads near it stay valid.

use glam::{Vec2, Vec3};
use std::collections::VecDeque;

/// How one texel is computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TexelSample {
    /// Texel index `y * R + x`.
    pub texel: u32,
    /// Triangle (index into the list given to [`rasterize_triangles`]).
    pub triangle: u32,
    /// Barycentric weights of its three corners (outside [0, 1] for dilated texels).
    pub bary: Vec3,
}

/// The rasterization of a set of UV triangles at one resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct RasterPlan {
    /// Resolution R (the map is R x R).
    pub res: usize,
    /// Texels inside a triangle, then dilated texels.
    pub samples: Vec<TexelSample>,
    /// How many of `samples` are inside a triangle.
    pub covered: usize,
    /// Per texel: 0 empty, 1 covered, 2 dilated.
    pub coverage: Vec<u8>,
}

/// UV in the unit square to continuous texel coordinates (texel centres at integers).
pub fn uv_to_texel(uv: Vec2, res: usize) -> Vec2 {
    Vec2::new(uv.x * res as f32 - 0.5, (1.0 - uv.y) * res as f32 - 0.5)
}

fn barycentric(p: Vec2, a: Vec2, b: Vec2, c: Vec2) -> Option<Vec3> {
    let d = (b - a).perp_dot(c - a);
    if d.abs() < 1e-12 {
        return None;
    }
    let w1 = (p - a).perp_dot(c - a) / d;
    let w2 = (b - a).perp_dot(p - a) / d;
    Some(Vec3::new(1.0 - w1 - w2, w1, w2))
}

/// Calls `f` with every (texel, triangle) pair whose texel centre lies in the triangle;
/// `tex` holds corners in continuous texel coordinates.
fn for_each_covering_sample(tex: &[[Vec2; 3]], res: usize, mut f: impl FnMut(TexelSample)) {
    for (ti, [a, b, c]) in tex.iter().enumerate() {
        let lo = a.min(*b).min(*c).floor().max(Vec2::ZERO);
        let hi = a.max(*b).max(*c).ceil().min(Vec2::splat(res as f32 - 1.0));
        if lo.x > hi.x || lo.y > hi.y {
            continue;
        }
        for y in lo.y as usize..=hi.y as usize {
            for x in lo.x as usize..=hi.x as usize {
                let Some(w) = barycentric(Vec2::new(x as f32, y as f32), *a, *b, *c) else {
                    continue;
                };
                if w.min_element() >= -1e-5 {
                    f(TexelSample {
                        texel: (y * res + x) as u32,
                        triangle: ti as u32,
                        bary: w,
                    });
                }
            }
        }
    }
}

/// Rasterizes `triangles` (corner UVs in the unit square) at `res`, dilating `dilate` rings.
/// Where triangles overlap, the first one keeps the texel.
pub fn rasterize_triangles(triangles: &[[Vec2; 3]], res: usize, dilate: usize) -> RasterPlan {
    rasterize_triangles_by(triangles, res, dilate, |_, _| 0.0)
}

/// Like [`rasterize_triangles`], but where triangles overlap the sample with the higher
/// `priority(triangle, bary)` keeps the texel (the outer layer of a garment, for example).
pub fn rasterize_triangles_by(
    triangles: &[[Vec2; 3]],
    res: usize,
    dilate: usize,
    priority: impl Fn(u32, Vec3) -> f32,
) -> RasterPlan {
    rasterize(triangles, res, dilate, priority, None)
}

/// [`rasterize_triangles_by`], also returning the covering samples the plan did not keep (the
/// lower-priority overlaps of each texel), ordered by triangle, then texel.
pub fn rasterize_triangles_with_overlaps_by(
    triangles: &[[Vec2; 3]],
    res: usize,
    dilate: usize,
    priority: impl Fn(u32, Vec3) -> f32,
) -> (RasterPlan, Vec<TexelSample>) {
    let mut overlaps = Vec::new();
    let plan = rasterize(triangles, res, dilate, priority, Some(&mut overlaps));
    overlaps.sort_unstable_by_key(|s| (s.triangle, s.texel));
    (plan, overlaps)
}

fn rasterize(
    triangles: &[[Vec2; 3]],
    res: usize,
    dilate: usize,
    priority: impl Fn(u32, Vec3) -> f32,
    mut overlaps: Option<&mut Vec<TexelSample>>,
) -> RasterPlan {
    let mut coverage = vec![0u8; res * res];
    let mut owner = vec![u32::MAX; res * res];
    let mut sample_of = vec![u32::MAX; res * res];
    let mut samples: Vec<TexelSample> = Vec::new();
    let tex: Vec<[Vec2; 3]> = triangles
        .iter()
        .map(|t| t.map(|uv| uv_to_texel(uv, res)))
        .collect();
    for_each_covering_sample(&tex, res, |sample| {
        let i = sample.texel as usize;
        if coverage[i] == 0 {
            coverage[i] = 1;
            owner[i] = sample.triangle;
            sample_of[i] = samples.len() as u32;
            samples.push(sample);
        } else {
            let old = samples[sample_of[i] as usize];
            let lost = if priority(sample.triangle, sample.bary) > priority(old.triangle, old.bary)
            {
                owner[i] = sample.triangle;
                samples[sample_of[i] as usize] = sample;
                old
            } else {
                sample
            };
            if let Some(o) = overlaps.as_deref_mut() {
                o.push(lost);
            }
        }
    });
    let covered = samples.len();
    // Breadth-first rings outwards from the covered texels.
    let mut queue: VecDeque<(usize, usize)> =
        samples.iter().map(|s| (s.texel as usize, 0)).collect();
    while let Some((i, d)) = queue.pop_front() {
        if d == dilate {
            continue;
        }
        let (x, y) = ((i % res) as i64, (i / res) as i64);
        for (dx, dy) in [
            (-1, 0),
            (1, 0),
            (0, -1),
            (0, 1),
            (-1, -1),
            (1, -1),
            (-1, 1),
            (1, 1),
        ] {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= res as i64 || ny >= res as i64 {
                continue;
            }
            let j = ny as usize * res + nx as usize;
            if coverage[j] != 0 {
                continue;
            }
            let t = owner[i];
            let [a, b, c] = tex[t as usize];
            if let Some(w) = barycentric(Vec2::new(nx as f32, ny as f32), a, b, c) {
                coverage[j] = 2;
                owner[j] = t;
                samples.push(TexelSample {
                    texel: j as u32,
                    triangle: t,
                    bary: w,
                });
                queue.push_back((j, d + 1));
            }
        }
    }
    RasterPlan {
        res,
        samples,
        covered,
        coverage,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_half_square_covers_half_the_texels_and_interpolates_exactly() {
        let tri = [[
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
        ]];
        let plan = rasterize_triangles(&tri, 32, 0);
        let frac = plan.covered as f32 / (32.0 * 32.0);
        assert!((frac - 0.5).abs() < 0.04, "covered {frac}");
        // Interpolating u gives back each texel centre's u.
        for s in &plan.samples {
            let x = (s.texel as usize % 32) as f32;
            let u = s.bary.y * 1.0; // corner values u = (0, 1, 0)
            assert!((u - (x + 0.5) / 32.0).abs() < 1e-5);
        }
    }

    #[test]
    fn dilation_extrapolates_linearly() {
        let tri = [[
            Vec2::new(0.25, 0.25),
            Vec2::new(0.75, 0.25),
            Vec2::new(0.25, 0.75),
        ]];
        let plan = rasterize_triangles(&tri, 64, 3);
        assert!(plan.samples.len() > plan.covered);
        for s in &plan.samples[plan.covered..] {
            let (x, y) = (
                (s.texel as usize % 64) as f32,
                (s.texel as usize / 64) as f32,
            );
            // u at the corners is (0.25, 0.75, 0.25); extrapolation is exact for a linear field.
            let u = s.bary.dot(Vec3::new(0.25, 0.75, 0.25));
            assert!((u - (x + 0.5) / 64.0).abs() < 1e-5);
            let v = s.bary.dot(Vec3::new(0.25, 0.25, 0.75));
            assert!((v - (1.0 - (y + 0.5) / 64.0)).abs() < 1e-5);
        }
    }
}
