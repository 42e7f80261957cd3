//! Procedural poses: per-joint limits in each bone's own frame, seeded, for dataset variety.
//!
//! A limit gives ranges (degrees) for flexion about the bone's X axis, twist about its Y axis
//! (along the bone) and side bending about its Z axis. Where the sign of a range matters
//! (knees bend backwards, elbows forwards), the limit names the direction the bone's tail must
//! move for a positive angle, and the sampler resolves the sign on the rig itself, so the table
//! does not depend on the rig's roll conventions.

use crate::rig::Pose;
use crate::rig::Skeleton;
use glam::{EulerRot, Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Ranges of one joint, degrees, in the bone frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    /// Flexion about the bone's X axis.
    pub flex: (f32, f32),
    /// Twist about the bone's Y axis.
    pub twist: (f32, f32),
    /// Side bend about the bone's Z axis.
    pub side: (f32, f32),
    /// Direction (world, rest pose) the tail moves for positive flexion, when it matters.
    pub flex_towards: Option<Vec3>,
    /// Direction (world, rest pose) the tail moves for positive side bend, when it matters.
    pub side_towards: Option<Vec3>,
}

const fn sym(flex: f32, twist: f32, side: f32) -> JointLimit {
    JointLimit {
        flex: (-flex, flex),
        twist: (-twist, twist),
        side: (-side, side),
        flex_towards: None,
        side_towards: None,
    }
}

/// The default limits of a cmu_mb bone (mirrored for the right side).
pub fn default_limit(bone: &str) -> JointLimit {
    let left = bone.starts_with("Left") || bone.starts_with('L') && !bone.starts_with("LowerBack");
    let out = if left { Vec3::X } else { -Vec3::X };
    let base = bone.trim_start_matches("Left").trim_start_matches("Right");
    match base {
        "Hips" => sym(10.0, 0.0, 8.0),
        "LowerBack" | "Spine" | "Spine1" => sym(12.0, 12.0, 8.0),
        "Neck" | "Neck1" => sym(12.0, 20.0, 10.0),
        "Head" => sym(15.0, 25.0, 10.0),
        "Shoulder" => sym(8.0, 0.0, 10.0),
        "Arm" => JointLimit {
            flex: (-35.0, 80.0),
            twist: (-35.0, 35.0),
            side: (-25.0, 70.0),
            flex_towards: Some(Vec3::Z),
            side_towards: Some(Vec3::Y),
        },
        "ForeArm" => JointLimit {
            flex: (0.0, 120.0),
            twist: (-40.0, 40.0),
            side: (0.0, 0.0),
            flex_towards: Some(Vec3::Z),
            side_towards: None,
        },
        "Hand" => sym(35.0, 10.0, 20.0),
        "UpLeg" => JointLimit {
            flex: (-20.0, 85.0),
            twist: (-25.0, 25.0),
            side: (-8.0, 35.0),
            flex_towards: Some(Vec3::Z),
            side_towards: Some(out),
        },
        "Leg" => JointLimit {
            flex: (0.0, 120.0),
            twist: (0.0, 0.0),
            side: (0.0, 0.0),
            flex_towards: Some(-Vec3::Z),
            side_towards: None,
        },
        "Foot" => sym(25.0, 5.0, 10.0),
        "ToeBase" => sym(20.0, 0.0, 0.0),
        _ if base.starts_with("HipJoint") || bone == "LHipJoint" || bone == "RHipJoint" => {
            sym(0.0, 0.0, 0.0)
        }
        _ => sym(12.0, 5.0, 8.0), // fingers and thumbs
    }
}

/// Seeded random poses within joint limits.
#[derive(Debug, Clone)]
pub struct PoseSampler {
    skeleton: Skeleton,
    limits: Vec<JointLimit>,
    rng: ChaCha8Rng,
    /// Fraction of each range used (0 rest pose, 1 full range). Default: `0.7`.
    pub amplitude: f32,
    /// Whether the root gets a random heading. Default: `true`.
    pub random_heading: bool,
}

fn resolve(
    range: (f32, f32),
    skeleton: &Skeleton,
    b: usize,
    axis: Vec3,
    towards: Option<Vec3>,
) -> (f32, f32) {
    let Some(dir) = towards else { return range };
    let (h, t, f) = (skeleton.heads[b], skeleton.tails[b], skeleton.frames[b]);
    let q = Quat::from_axis_angle(f * axis, 10f32.to_radians());
    let moved = h + q * (t - h) - t;
    if moved.dot(dir) >= 0.0 {
        range
    } else {
        (-range.1, -range.0)
    }
}

impl PoseSampler {
    /// A sampler on `skeleton` with the default limits and `seed`.
    pub fn new(skeleton: &Skeleton, seed: u64) -> Self {
        let limits = (0..skeleton.len())
            .map(|b| {
                let mut l = default_limit(&skeleton.names[b]);
                l.flex = resolve(l.flex, skeleton, b, Vec3::X, l.flex_towards);
                l.side = resolve(l.side, skeleton, b, Vec3::Z, l.side_towards);
                l.flex_towards = None;
                l.side_towards = None;
                l
            })
            .collect();
        PoseSampler {
            skeleton: skeleton.clone(),
            limits,
            rng: ChaCha8Rng::seed_from_u64(seed),
            amplitude: 0.7,
            random_heading: true,
        }
    }

    /// The resolved limits, one a bone (signs fixed for this rig).
    pub fn limits(&self) -> &[JointLimit] {
        &self.limits
    }

    /// The next random pose.
    pub fn next_pose(&mut self) -> Pose {
        let n = self.skeleton.len();
        let mut pose = Pose::rest(n);
        let a = self.amplitude.clamp(0.0, 1.0);
        for b in 0..n {
            let l = self.limits[b];
            let mut draw = |r: (f32, f32)| {
                let (lo, hi) = (r.0 * a, r.1 * a);
                if hi > lo {
                    self.rng.random_range(lo..hi).to_radians()
                } else {
                    lo.to_radians()
                }
            };
            let (x, y, z) = (draw(l.flex), draw(l.twist), draw(l.side));
            let f = self.skeleton.frames[b];
            pose.rotations[b] =
                (f * Quat::from_euler(EulerRot::ZXY, z, x, y) * f.inverse()).normalize();
        }
        let root = self.skeleton.root();
        if self.random_heading {
            let h = self
                .rng
                .random_range(-std::f32::consts::PI..std::f32::consts::PI);
            pose.rotations[root] = (Quat::from_rotation_y(h) * pose.rotations[root]).normalize();
        }
        pose
    }

    /// Angles (flex, twist, side) in degrees of bone `b` in `pose`, in the bone frame.
    pub fn angles(&self, pose: &Pose, b: usize) -> (f32, f32, f32) {
        let f = self.skeleton.frames[b];
        let e = f.inverse() * pose.rotations[b] * f;
        let (z, x, y) = e.to_euler(EulerRot::ZXY);
        (x.to_degrees(), y.to_degrees(), z.to_degrees())
    }
}
