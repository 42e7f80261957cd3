//! Synthetic scans for InferNet (the paper's Sec. 7): points on a posed garment's surface with
//! the defects of real scans. Points are drawn area-weighted over the triangles (so a scan
//! shares no vertex order or count with the garment), holes are cut where a real scanner would
//! not see (random patches dropped until the asked share is gone, as an arm or the body
//! occludes), Gaussian noise is added, and the order is shuffled. Everything is seeded.

use crate::body::{MeshId, PosedBody, ShapedBody, SkinningMethod};
use crate::dataset::AnimDataset;
use crate::dataset::Sequence;
use crate::dataset::body_point_vertices;
use crate::geometry::TriangleBvh;
use crate::{Error, Result};
use glam::Vec3;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};

/// How a scan is made.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScanSpec {
    /// Points drawn on the surface before holes are cut.
    pub points: usize,
    /// Share of the points dropped in patches, 0 to 1 (the range is 0 to 0.3).
    pub occlusion: f32,
    /// Standard deviation of the noise, metres (up to 0.003).
    pub noise_m: f32,
    /// Seed of the draw.
    pub seed: u64,
    /// Scan the garment skinned through its binding on the frame's pose instead of the
    /// simulated frame (what a user gets who poses a garment without simulating it).
    pub skinned: bool,
}

/// Radius of a hole, metres, at most: large enough to take out a patch a scanner misses (under
/// an arm), small enough that a 30 % occlusion is several holes.
const HOLE_RADIUS_M: f32 = 0.08;

/// Area-weighted points on the triangles `triangles` of `positions`.
pub fn sample_surface<R: Rng>(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    n: usize,
    rng: &mut R,
) -> Vec<Vec3> {
    let mut cumulative = Vec::with_capacity(triangles.len());
    let mut total = 0.0f64;
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        total += 0.5 * (b - a).cross(c - a).length() as f64;
        cumulative.push(total);
    }
    if total <= 0.0 {
        return Vec::new();
    }
    (0..n)
        .map(|_| {
            let x = rng.random::<f64>() * total;
            let i = cumulative
                .partition_point(|&c| c < x)
                .min(triangles.len() - 1);
            let [a, b, c] = triangles[i].map(|v| positions[v as usize]);
            // Uniform in the triangle: fold the unit square's upper half back.
            let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            a + (b - a) * u + (c - a) * v
        })
        .collect()
}

/// Drops points in random patches until at least `fraction` of them are gone: each patch is
/// the points within a random radius (up to 8 cm) of a random remaining point.
pub fn cut_holes<R: Rng>(points: &mut Vec<Vec3>, fraction: f32, rng: &mut R) {
    let target = ((points.len() as f32) * fraction.clamp(0.0, 1.0)).round() as usize;
    let keep_at_least = points.len() - target;
    while points.len() > keep_at_least && !points.is_empty() {
        let centre = points[rng.random_range(0..points.len())];
        let r = HOLE_RADIUS_M * (0.4 + 0.6 * rng.random::<f32>());
        let before = points.len();
        // Drop the patch's points, nearest first, no further than the target.
        let mut inside: Vec<(f32, usize)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (p.distance_squared(centre), i))
            .filter(|(d, _)| *d <= r * r)
            .collect();
        inside.sort_by(|a, b| a.0.total_cmp(&b.0));
        inside.truncate(before - keep_at_least);
        let mut drop = vec![false; before];
        for (_, i) in inside {
            drop[i] = true;
        }
        let mut i = 0;
        points.retain(|_| {
            i += 1;
            !drop[i - 1]
        });
    }
}

/// Adds Gaussian noise of deviation `sigma` (metres) to every coordinate.
pub fn add_noise<R: Rng>(points: &mut [Vec3], sigma: f32, rng: &mut R) {
    if sigma <= 0.0 {
        return;
    }
    let mut gauss = || {
        // Box–Muller.
        let u: f32 = rng.random::<f32>().max(1e-12);
        let v: f32 = rng.random();
        (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * v).cos()
    };
    for p in points {
        *p += Vec3::new(gauss(), gauss(), gauss()) * sigma;
    }
}

/// A synthetic scan of the surface `triangles` of `positions` made as `spec` says.
pub fn synthetic_scan(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    spec: &ScanSpec,
) -> Result<Vec<Vec3>> {
    if !(0.0..=1.0).contains(&spec.occlusion)
        || spec.noise_m.is_nan()
        || spec.noise_m < 0.0
        || spec.points == 0
    {
        return Err(Error::InvalidArgument(format!(
            "scan spec {spec:?}: occlusion must be in [0, 1], noise at least 0, points at least 1"
        )));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(spec.seed);
    let mut points = sample_surface(positions, triangles, spec.points, &mut rng);
    if points.is_empty() {
        return Err(Error::InvalidArgument(
            "the surface to scan has no area".into(),
        ));
    }
    cut_holes(&mut points, spec.occlusion, &mut rng);
    add_noise(&mut points, spec.noise_m, &mut rng);
    points.shuffle(&mut rng);
    Ok(points)
}

/// Where a scan point sits on the body: its closest point on the posed body surface carried
/// back to the rest pose. A network that sees these sees the garment roughly as it hangs at
/// rest, whatever the pose: the style is what a scan tells, the pose is noise to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyAnchor {
    /// Body triangle of the closest point.
    pub triangle: u32,
    /// Its barycentric weights there.
    pub bary: Vec3,
    /// Rest-pose position of the closest body point (about the rest root joint).
    pub rest: Vec3,
    /// Signed distance from it along the posed body normal, metres (negative inside).
    pub distance: f32,
    /// The point moved to the rest pose: `rest` plus `distance` along the rest normal there.
    pub rest_point: Vec3,
}

/// The median of the scan points' distances from the body surface, metres (0 for no points):
/// how well a scan sits on the body it is given. A garment worn on that body lies within a
/// few centimetres of it for the most part, however loose its hems; a scan in other units or
/// axes, or on a body posed otherwise, lies decimetres off.
pub fn median_body_distance(anchors: &[BodyAnchor]) -> f32 {
    let mut d: Vec<f32> = anchors.iter().map(|a| a.distance.abs()).collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    *d.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// A scan ready for InferNet: its points and the posed body's, both in the body's root frame
/// about its root joint (so neither where the body stands nor its heading shows), with each
/// point's place on the body.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanSample {
    /// Scan points.
    pub scan: Vec<Vec3>,
    /// Body points (`point_samples::BODY_POINTS` body vertices).
    pub body: Vec<Vec3>,
    /// Each scan point's [`BodyAnchor`].
    pub anchors: Vec<BodyAnchor>,
    /// Rest positions of the body points (about the rest root joint).
    pub body_rest: Vec<Vec3>,
}

/// The [`BodyAnchor`] of each of `points` (world frame) on `posed`, a pose of `body`.
pub fn body_anchors(body: &ShapedBody, posed: &PosedBody, points: &[Vec3]) -> Vec<BodyAnchor> {
    let model = &body.model;
    let mesh = model.mesh(MeshId::Body);
    let bvh = TriangleBvh::new(posed.mesh_positions(model, MeshId::Body), &mesh.triangles);
    let rest = body.mesh_rest(MeshId::Body);
    let rest_root = posed.root.rest_root;
    points
        .iter()
        .map(|&p| {
            let Some(hit) = bvh.closest(p) else {
                return BodyAnchor {
                    triangle: 0,
                    bary: Vec3::X,
                    rest: Vec3::ZERO,
                    distance: 0.0,
                    rest_point: Vec3::ZERO,
                };
            };
            let t = mesh.triangles[hit.triangle as usize].map(|i| i as usize);
            let w = hit.bary;
            let blend = |v: &[Vec3]| v[t[0]] * w.x + v[t[1]] * w.y + v[t[2]] * w.z;
            let n_posed = blend(&posed.body_normals);
            let n_rest = blend(&body.body_rest_normals).normalize_or_zero();
            let sign = if (p - hit.point).dot(n_posed) < 0.0 {
                -1.0
            } else {
                1.0
            };
            let distance = sign * hit.distance;
            let r = blend(rest) - rest_root;
            BodyAnchor {
                triangle: hit.triangle,
                bary: w,
                rest: r,
                distance,
                rest_point: r + n_rest * distance,
            }
        })
        .collect()
}

/// [`ScanSample`] of world-frame scan points `scan` around `posed`, a pose of `body`.
pub fn scan_sample(body: &ShapedBody, posed: &PosedBody, scan: &[Vec3]) -> ScanSample {
    let model = &body.model;
    let rf = posed.root;
    let to_root = |p: Vec3| rf.point_to_root(p) - rf.rest_root;
    let pb = posed.mesh_positions(model, MeshId::Body);
    let rest = body.mesh_rest(MeshId::Body);
    let picks = body_point_vertices(pb.len());
    ScanSample {
        scan: scan.iter().map(|p| to_root(*p)).collect(),
        body: picks.iter().map(|&i| to_root(pb[i as usize])).collect(),
        anchors: body_anchors(body, posed, scan),
        body_rest: picks
            .iter()
            .map(|&i| rest[i as usize] - rf.rest_root)
            .collect(),
    }
}

impl AnimDataset<'_> {
    /// A synthetic scan (made as `spec` says) of frame `frame` of `seq`, whose garment must be
    /// prepared: the simulated garment (or the skinned one) posed in the world, scanned, with
    /// the body around it.
    pub fn scan_sample(&self, seq: &Sequence, frame: usize, spec: &ScanSpec) -> Result<ScanSample> {
        let garment = self.prepared(seq.garment).ok_or_else(|| {
            Error::InvalidArgument(format!("garment {} is not prepared", seq.garment))
        })?;
        let (pose, offsets) = seq
            .poses
            .get(frame)
            .zip(seq.offsets.get(frame))
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "the sequence has {} frames, not {}",
                    seq.poses.len(),
                    frame + 1
                ))
            })?;
        let (_, body, _) = &self.bodies[garment.body];
        let posed = body.pose(pose, SkinningMethod::Linear)?;
        let world = if spec.skinned {
            garment.prep.skinned(body, &posed.skeleton)
        } else {
            garment
                .maps
                .layout()
                .world(self.body_model(), &posed, &garment.prep, offsets)
        };
        let points = synthetic_scan(&world, &garment.prep.garment.triangles, spec)?;
        Ok(scan_sample(body, &posed, &points))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square in the XY plane, two triangles.
    fn square() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        (
            vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            vec![[0, 1, 2], [0, 2, 3]],
        )
    }

    #[test]
    fn the_median_body_distance_ignores_the_side_and_a_minority_far_off() {
        let at = |distance: f32| BodyAnchor {
            triangle: 0,
            bary: Vec3::X,
            rest: Vec3::ZERO,
            distance,
            rest_point: Vec3::ZERO,
        };
        let anchors: Vec<BodyAnchor> = [0.01, -0.02, 0.03, 0.9, 1.2].map(at).into();
        assert_eq!(median_body_distance(&anchors), 0.03);
        assert_eq!(median_body_distance(&[]), 0.0);
    }

    #[test]
    fn samples_cover_the_surface_uniformly_and_stay_on_it() {
        let (p, t) = square();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let s = sample_surface(&p, &t, 4000, &mut rng);
        assert_eq!(s.len(), 4000);
        assert!(
            s.iter()
                .all(|q| q.z == 0.0 && q.x >= -1e-6 && q.x <= 1.0 + 1e-6)
        );
        // Each quadrant of the square holds about a quarter of the points.
        let left_bottom = s.iter().filter(|q| q.x < 0.5 && q.y < 0.5).count();
        assert!(
            (left_bottom as f32 / 4000.0 - 0.25).abs() < 0.03,
            "{left_bottom}"
        );
    }

    #[test]
    fn holes_take_the_asked_share_in_patches() {
        let (p, t) = square();
        let spec = ScanSpec {
            points: 2000,
            occlusion: 0.3,
            noise_m: 0.0,
            seed: 4,
            skinned: false,
        };
        let s = synthetic_scan(&p, &t, &spec).unwrap();
        assert_eq!(s.len(), 1400);
        assert_eq!(s, synthetic_scan(&p, &t, &spec).unwrap(), "seeded");
        // A patch is a hole: some point of the full draw has no scan point near it.
        let full = synthetic_scan(
            &p,
            &t,
            &ScanSpec {
                occlusion: 0.0,
                ..spec
            },
        )
        .unwrap();
        assert_eq!(full.len(), 2000);
        let gap = full
            .iter()
            .map(|q| s.iter().map(|r| r.distance(*q)).fold(f32::MAX, f32::min))
            .fold(0.0f32, f32::max);
        assert!(gap > 0.02, "the largest hole is {gap} m across");
    }

    #[test]
    fn noise_has_the_asked_deviation_and_bad_specs_are_refused() {
        let (p, t) = square();
        let spec = ScanSpec {
            points: 5000,
            occlusion: 0.0,
            noise_m: 0.003,
            seed: 2,
            skinned: false,
        };
        let s = synthetic_scan(&p, &t, &spec).unwrap();
        let sd = (s.iter().map(|q| (q.z * q.z) as f64).sum::<f64>() / s.len() as f64).sqrt();
        assert!((sd - 0.003).abs() < 0.0003, "{sd}");
        for bad in [
            ScanSpec {
                occlusion: 1.5,
                ..spec
            },
            ScanSpec {
                noise_m: f32::NAN,
                ..spec
            },
            ScanSpec { points: 0, ..spec },
        ] {
            assert!(synthetic_scan(&p, &t, &bad).is_err(), "{bad:?}");
        }
        assert!(synthetic_scan(&[Vec3::ZERO; 3], &[[0, 1, 2]], &spec).is_err());
    }
}
