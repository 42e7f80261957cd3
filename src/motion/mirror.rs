//! Mirroring a clip left to right (about the body's sagittal plane, x = 0) and taking the
//! horizontal root motion out of it (an in-place clip), for crowds that reuse a few clips.

use crate::motion::RetargetedClip;
use crate::rig::Pose;
use crate::rig::Skeleton;
use crate::{Error, Result};
use glam::{Quat, Vec3};

/// The bone that mirrors each bone of `skeleton`: `Left*` ↔ `Right*` and `L*` ↔ `R*` (the
/// cmu_mb names), a centre bone is its own. A side bone whose partner is missing is an error.
pub fn mirror_bones(skeleton: &Skeleton) -> Result<Vec<usize>> {
    let partner_name = |n: &str| -> Option<String> {
        if let Some(rest) = n.strip_prefix("Left") {
            Some(format!("Right{rest}"))
        } else if let Some(rest) = n.strip_prefix("Right") {
            Some(format!("Left{rest}"))
        } else if n.len() > 1 && n.starts_with('L') && n[1..].starts_with(char::is_uppercase) {
            Some(format!("R{}", &n[1..]))
        } else if n.len() > 1 && n.starts_with('R') && n[1..].starts_with(char::is_uppercase) {
            Some(format!("L{}", &n[1..]))
        } else {
            None
        }
    };
    skeleton
        .names
        .iter()
        .enumerate()
        .map(|(b, n)| match partner_name(n) {
            None => Ok(b),
            Some(p) => skeleton.bone(&p).ok_or_else(|| {
                Error::InvalidArgument(format!("bone `{n}` has no mirror bone `{p}` in the rig"))
            }),
        })
        .collect()
}

/// A rotation reflected through the plane x = 0: `M R M` with `M = diag(-1, 1, 1)`.
fn mirror_rotation(q: Quat) -> Quat {
    Quat::from_xyzw(q.x, -q.y, -q.z, q.w)
}

/// The pose reflected through x = 0: each bone takes its partner's reflected rotation (rest-
/// aligned rotations compose, and reflection is a homomorphism, so locals mirror like worlds).
pub fn mirror_pose(pose: &Pose, partners: &[usize]) -> Pose {
    let t = pose.root_translation;
    Pose {
        root_translation: Vec3::new(-t.x, t.y, t.z),
        rotations: partners
            .iter()
            .map(|&p| mirror_rotation(pose.rotations[p]))
            .collect(),
    }
}

impl RetargetedClip {
    /// The clip mirrored left to right on `skeleton` (the rig it was retargeted onto).
    pub fn mirrored(&self, skeleton: &Skeleton) -> Result<RetargetedClip> {
        let partners = mirror_bones(skeleton)?;
        Ok(RetargetedClip {
            poses: self
                .poses
                .iter()
                .map(|p| mirror_pose(p, &partners))
                .collect(),
            frame_time: self.frame_time,
        })
    }

    /// The clip with its horizontal root motion removed (the root keeps its height and
    /// rotation), as engines play locomotion in place.
    pub fn in_place(&self) -> RetargetedClip {
        RetargetedClip {
            poses: self
                .poses
                .iter()
                .map(|p| Pose {
                    root_translation: Vec3::new(0.0, p.root_translation.y, 0.0),
                    rotations: p.rotations.clone(),
                })
                .collect(),
            frame_time: self.frame_time,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn skeleton() -> Skeleton {
        Skeleton {
            names: ["Hips", "LeftArm", "RightArm", "LThumb", "RThumb"]
                .map(String::from)
                .to_vec(),
            parents: vec![None, Some(0), Some(0), Some(1), Some(2)],
            heads: vec![
                Vec3::ZERO,
                Vec3::new(0.2, 0.0, 0.0),
                Vec3::new(-0.2, 0.0, 0.0),
                Vec3::new(0.5, 0.0, 0.0),
                Vec3::new(-0.5, 0.0, 0.0),
            ],
            tails: vec![Vec3::Y; 5],
            frames: vec![Quat::IDENTITY; 5],
        }
    }

    #[test]
    fn partners_swap_sides_and_mirrored_joints_are_reflections() {
        let s = skeleton();
        assert_eq!(mirror_bones(&s).unwrap(), vec![0, 2, 1, 4, 3]);
        let mut pose = Pose::rest(5);
        pose.root_translation = Vec3::new(0.3, 0.1, -0.2);
        pose.rotations[0] = Quat::from_rotation_y(0.4) * Quat::from_rotation_x(0.2);
        pose.rotations[1] = Quat::from_rotation_z(0.7);
        pose.rotations[3] = Quat::from_rotation_x(-0.3);
        let m = mirror_pose(&pose, &mirror_bones(&s).unwrap());
        let (a, b) = (s.forward(&pose), s.forward(&m));
        let reflect = |v: Vec3| Vec3::new(-v.x, v.y, v.z);
        for (i, j) in [(0, 0), (1, 2), (2, 1), (3, 4), (4, 3)] {
            assert!(
                b.heads[j].distance(reflect(a.heads[i])) < 1e-5,
                "head {j}: {} vs {}",
                b.heads[j],
                reflect(a.heads[i])
            );
            assert!(b.tails[j].distance(reflect(a.tails[i])) < 1e-5);
        }
        // Mirroring twice gives the pose back.
        let back = mirror_pose(&m, &mirror_bones(&s).unwrap());
        assert!(back.root_translation.distance(pose.root_translation) < 1e-6);
        for (x, y) in back.rotations.iter().zip(&pose.rotations) {
            assert!(x.dot(*y).abs() > 1.0 - 1e-6);
        }
    }

    #[test]
    fn a_side_bone_without_its_partner_is_an_error() {
        let mut s = skeleton();
        s.names[2] = "Spine".into();
        assert!(mirror_bones(&s).is_err());
    }
}
