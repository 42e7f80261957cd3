//! The skeleton: joints, bone frames, forward kinematics and the root frame (joints are placed
//! on a shaped body by `body::place_skeleton`).
//!
//! Rotations are *rest-aligned*: a bone's world rotation is the rotation that carries the bone
//! from its rest placement to its posed one (identity in the rest pose), and a pose stores each
//! bone's rotation relative to its parent's, `world[b] = world[parent] * local[b]`. Skinning then
//! needs no bind matrices: a rest point `v` on bone `b` goes to `world[b] (v - head[b]) + head'[b]`.

use crate::rig::Pose;
use glam::{Quat, Vec3};

/// Joints of a rig for one body shape (rest pose, metres, Y up).
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// Bone names.
    pub names: Vec<String>,
    /// Parent of each bone (parents first).
    pub parents: Vec<Option<usize>>,
    /// Rest head positions.
    pub heads: Vec<Vec3>,
    /// Rest tail positions.
    pub tails: Vec<Vec3>,
    /// Rest bone frames (Blender convention: local Y along the bone, rolled), bone to world.
    pub frames: Vec<Quat>,
}

/// A skeleton in a pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PosedSkeleton {
    /// World (rest-aligned) rotation of each bone.
    pub rotations: Vec<Quat>,
    /// Posed head positions.
    pub heads: Vec<Vec3>,
    /// Posed tail positions.
    pub tails: Vec<Vec3>,
}

/// Rotation that maps the rig's Z-up frame to the project's Y-up frame: (x, y, z) -> (x, z, -y).
pub fn z_up_to_y_up() -> Quat {
    Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2)
}

/// Blender's bone frame from head, tail and roll, with head and tail in Y-up coordinates and the
/// roll defined in the rig's original Z-up frame.
pub fn bone_frame(head: Vec3, tail: Vec3, roll: f32) -> Quat {
    let c = z_up_to_y_up();
    let dir_z_up = (c.inverse() * (tail - head)).normalize_or(Vec3::Y);
    let align = if dir_z_up.dot(Vec3::Y) < -0.9999 {
        // Blender's special case for a bone pointing straight down -Y.
        Quat::from_rotation_z(std::f32::consts::PI)
    } else {
        Quat::from_rotation_arc(Vec3::Y, dir_z_up)
    };
    (c * align * Quat::from_rotation_y(roll)).normalize()
}

impl Skeleton {
    /// Number of bones.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True for a rig with no bones.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Index of the bone named `name`.
    pub fn bone(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Children of bone `b`.
    pub fn children(&self, b: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.len()).filter(move |&c| self.parents[c] == Some(b))
    }

    /// Index of the root bone (the first without a parent).
    pub fn root(&self) -> usize {
        self.parents.iter().position(Option::is_none).unwrap_or(0)
    }

    /// Forward kinematics. The pose must have one rotation per bone (checked by
    /// [`Pose::validate`]); the root head moves by `pose.root_translation`.
    pub fn forward(&self, pose: &Pose) -> PosedSkeleton {
        let n = self.len();
        let mut rotations = vec![Quat::IDENTITY; n];
        let mut heads = vec![Vec3::ZERO; n];
        for b in 0..n {
            let local = pose.rotations.get(b).copied().unwrap_or(Quat::IDENTITY);
            match self.parents[b] {
                Some(p) => {
                    rotations[b] = (rotations[p] * local).normalize();
                    heads[b] = heads[p] + rotations[p] * (self.heads[b] - self.heads[p]);
                }
                None => {
                    rotations[b] = local;
                    heads[b] = self.heads[b] + pose.root_translation;
                }
            }
        }
        let tails = (0..n)
            .map(|b| heads[b] + rotations[b] * (self.tails[b] - self.heads[b]))
            .collect();
        PosedSkeleton {
            rotations,
            heads,
            tails,
        }
    }

    /// The pose (root translation and parent-relative rotations) a posed skeleton is in: the
    /// inverse of [`Skeleton::forward`], up to rounding.
    pub fn pose_of(&self, posed: &PosedSkeleton) -> Pose {
        let root = self.root();
        Pose {
            root_translation: posed.heads[root] - self.heads[root],
            rotations: self
                .parents
                .iter()
                .enumerate()
                .map(|(b, parent)| match parent {
                    Some(p) => (posed.rotations[*p].inverse() * posed.rotations[b]).normalize(),
                    None => posed.rotations[b],
                })
                .collect(),
        }
    }
}

impl PosedSkeleton {
    /// Heading (yaw about +Y) of the root bone: the angle of its rotated forward axis (+Z).
    pub fn heading(&self, root: usize) -> f32 {
        let f = self.rotations[root] * Vec3::Z;
        f.x.atan2(f.z)
    }
}

/// The character's root frame: root translation and heading removed, so that a pose gives the
/// same root-frame geometry wherever the character stands and whichever way it faces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootFrame {
    /// Rest position of the root joint.
    pub rest_root: Vec3,
    /// Posed position of the root joint.
    pub posed_root: Vec3,
    /// Heading rotation (about +Y).
    pub heading: Quat,
}

impl RootFrame {
    /// The root frame of a posed skeleton.
    pub fn of(skeleton: &Skeleton, posed: &PosedSkeleton) -> RootFrame {
        let r = skeleton.root();
        RootFrame {
            rest_root: skeleton.heads[r],
            posed_root: posed.heads[r],
            heading: Quat::from_rotation_y(posed.heading(r)),
        }
    }

    /// A world point in the root frame.
    pub fn point_to_root(&self, p: Vec3) -> Vec3 {
        self.rest_root + self.heading.inverse() * (p - self.posed_root)
    }

    /// A world direction in the root frame.
    pub fn dir_to_root(&self, d: Vec3) -> Vec3 {
        self.heading.inverse() * d
    }

    /// A root-frame point in the world.
    pub fn point_to_world(&self, p: Vec3) -> Vec3 {
        self.posed_root + self.heading * (p - self.rest_root)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain() -> Skeleton {
        let heads = vec![Vec3::ZERO, Vec3::Y, Vec3::new(0.0, 2.0, 0.0)];
        let tails = vec![Vec3::Y, Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, 3.0, 0.0)];
        Skeleton {
            names: vec!["a".into(), "b".into(), "c".into()],
            parents: vec![None, Some(0), Some(1)],
            frames: heads
                .iter()
                .zip(&tails)
                .map(|(h, t)| bone_frame(*h, *t, 0.0))
                .collect(),
            heads,
            tails,
        }
    }

    #[test]
    fn rest_pose_is_identity() {
        let s = chain();
        let p = s.forward(&Pose::rest(3));
        for b in 0..3 {
            assert!(p.heads[b].distance(s.heads[b]) < 1e-6);
            assert!(p.tails[b].distance(s.tails[b]) < 1e-6);
        }
    }

    #[test]
    fn rotations_compose_down_the_chain() {
        let s = chain();
        let mut pose = Pose::rest(3);
        pose.rotations[1] = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        pose.root_translation = Vec3::new(1.0, 0.0, 0.0);
        let p = s.forward(&pose);
        // Bone b turns 90 degrees about +Z at its head (1, 1, 0): its tail goes to (0, 1, 0).
        assert!(p.heads[1].distance(Vec3::new(1.0, 1.0, 0.0)) < 1e-6);
        assert!(p.tails[1].distance(Vec3::new(0.0, 1.0, 0.0)) < 1e-6);
        assert!(p.tails[2].distance(Vec3::new(-1.0, 1.0, 0.0)) < 1e-6);
    }

    #[test]
    fn pose_of_inverts_forward_kinematics() {
        let s = chain();
        let mut pose = Pose::rest(3);
        pose.rotations[0] = Quat::from_rotation_y(0.7);
        pose.rotations[1] = Quat::from_rotation_z(-0.4) * Quat::from_rotation_x(0.3);
        pose.rotations[2] = Quat::from_rotation_x(1.1);
        pose.root_translation = Vec3::new(0.2, -0.1, 0.5);
        let back = s.pose_of(&s.forward(&pose));
        assert!(back.root_translation.distance(pose.root_translation) < 1e-6);
        for (a, b) in back.rotations.iter().zip(&pose.rotations) {
            assert!(a.dot(*b).abs() > 1.0 - 1e-6, "{a:?} {b:?}");
        }
    }

    #[test]
    fn bone_frame_y_axis_follows_the_bone() {
        let h = Vec3::new(0.1, 0.2, 0.3);
        for t in [
            Vec3::new(0.5, 0.2, 0.3),
            Vec3::new(0.1, -1.0, 0.3),
            Vec3::new(0.1, 0.2, -2.0),
        ] {
            for roll in [0.0, 1.0, -2.5] {
                let f = bone_frame(h, t, roll);
                assert!((f * Vec3::Y).dot((t - h).normalize()) > 0.99999);
            }
        }
    }

    #[test]
    fn root_frame_removes_translation_and_heading() {
        let s = chain();
        let mut pose = Pose::rest(3);
        pose.rotations[0] = Quat::from_rotation_y(1.2);
        pose.root_translation = Vec3::new(3.0, 0.5, -2.0);
        let p = s.forward(&pose);
        let rf = RootFrame::of(&s, &p);
        for b in 0..3 {
            assert!(rf.point_to_root(p.tails[b]).distance(s.tails[b]) < 1e-5);
        }
        let q = rf.point_to_world(Vec3::new(0.3, 0.1, 0.2));
        assert!(rf.point_to_root(q).distance(Vec3::new(0.3, 0.1, 0.2)) < 1e-6);
    }
}
