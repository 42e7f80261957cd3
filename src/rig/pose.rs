//! A pose of the cmu_mb rig: root translation plus one rest-aligned local rotation a bone.

use crate::{Error, Result};
use glam::{Quat, Vec3};

/// Largest root displacement from the rest position a pose may have, metres.
pub const MAX_ROOT_DISTANCE_M: f32 = 10_000.0;

/// A pose (see `body::rig` for the rotation convention).
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Displacement of the root joint from its rest position, metres.
    pub root_translation: Vec3,
    /// Rotation of each bone relative to its parent, rest-aligned (identity = rest).
    pub rotations: Vec<Quat>,
}

impl Pose {
    /// The rest pose of a rig with `bones` bones.
    pub fn rest(bones: usize) -> Self {
        Pose {
            root_translation: Vec3::ZERO,
            rotations: vec![Quat::IDENTITY; bones],
        }
    }

    /// Refuses NaN or infinite values, non-unit rotations, an absurd root translation, and a
    /// bone count that does not match the rig.
    pub fn validate(&self, bones: usize) -> Result<()> {
        let bad = |m: String| {
            Err(Error::InvalidPose {
                frame: None,
                message: m,
            })
        };
        if self.rotations.len() != bones {
            return bad(format!(
                "{} rotations for a rig of {bones} bones",
                self.rotations.len()
            ));
        }
        if !self.root_translation.is_finite() {
            return bad(format!(
                "root translation {:?} is not finite",
                self.root_translation
            ));
        }
        if self.root_translation.length() > MAX_ROOT_DISTANCE_M {
            return bad(format!(
                "root translation {:?} is out of range",
                self.root_translation
            ));
        }
        for (b, q) in self.rotations.iter().enumerate() {
            if !q.is_finite() {
                return bad(format!("rotation of bone {b} is not finite"));
            }
            if (q.length() - 1.0).abs() > 1e-3 {
                return bad(format!(
                    "rotation of bone {b} is not a unit quaternion (|q| = {})",
                    q.length()
                ));
            }
        }
        Ok(())
    }

    /// Interpolates two poses: slerp per bone, lerp of the root.
    pub fn interpolate(&self, other: &Pose, t: f32) -> Pose {
        Pose {
            root_translation: self.root_translation.lerp(other.root_translation, t),
            rotations: self
                .rotations
                .iter()
                .zip(&other.rotations)
                .map(|(a, b)| a.slerp(*b, t).normalize())
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_refuses_bad_poses() {
        let mut p = Pose::rest(3);
        assert!(p.validate(3).is_ok());
        assert!(p.validate(4).is_err());
        p.rotations[1] = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
        assert!(matches!(p.validate(3), Err(Error::InvalidPose { .. })));
        p.rotations[1] = Quat::from_xyzw(0.0, 0.0, 0.0, 2.0);
        assert!(p.validate(3).is_err());
        p.rotations[1] = Quat::IDENTITY;
        p.root_translation.x = f32::INFINITY;
        assert!(p.validate(3).is_err());
        p.root_translation.x = 1e6;
        assert!(p.validate(3).is_err());
    }

    #[test]
    fn interpolation_halfway() {
        let a = Pose::rest(1);
        let mut b = Pose::rest(1);
        b.rotations[0] = Quat::from_rotation_y(1.0);
        b.root_translation = Vec3::X;
        let m = a.interpolate(&b, 0.5);
        assert!(m.rotations[0].angle_between(Quat::from_rotation_y(0.5)) < 1e-5);
        assert!(m.root_translation.distance(Vec3::X * 0.5) < 1e-6);
    }
}
