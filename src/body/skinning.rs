//! Linear blend and dual-quaternion skinning over rows of the bundle's sparse weights.
//!
//! Both take rest-aligned bone transforms (see `rig.rs`), so a rest-pose transform set is the
//! identity and skinning reproduces the rest mesh exactly.

use crate::body::SkinWeights;
use crate::rig::{PosedSkeleton, Skeleton};
use glam::{Mat3A, Quat, Vec3, Vec3A};

/// Per-bone rigid transforms `v -> rot * v + trans` from rest to pose.
#[derive(Debug, Clone, Default)]
pub struct BoneTransforms {
    /// Rotations.
    pub rotations: Vec<Quat>,
    /// The same rotations as matrices (for blending).
    pub matrices: Vec<Mat3A>,
    /// Translations.
    pub translations: Vec<Vec3A>,
}

impl BoneTransforms {
    /// Transforms that carry `rest` onto `posed`.
    pub fn new(rest: &Skeleton, posed: &PosedSkeleton) -> Self {
        let n = rest.len();
        let mut t = BoneTransforms::default();
        for b in 0..n {
            let r = posed.rotations[b];
            t.rotations.push(r);
            t.matrices.push(Mat3A::from_quat(r));
            t.translations
                .push(Vec3A::from(posed.heads[b] - r * rest.heads[b]));
        }
        t
    }
}

/// Skinning method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SkinningMethod {
    /// Linear blend skinning (the game-engine default).
    #[default]
    Linear,
    /// Dual-quaternion skinning (no candy-wrapper collapse at twisted joints).
    DualQuaternion,
}

/// Skins rows `first..first + out.len()` of `rest` into `out` (and rest normals into `normals`
/// when both are given) by linear blend skinning.
pub fn skin_linear(
    rest: &[Vec3],
    rest_normals: Option<&[Vec3]>,
    weights: &SkinWeights,
    first: usize,
    t: &BoneTransforms,
    out: &mut [Vec3],
    mut normals: Option<&mut [Vec3]>,
) {
    for (k, o) in out.iter_mut().enumerate() {
        let r = first + k;
        let (m, tr) = blended_transform(weights, r, t);
        *o = Vec3::from(m * Vec3A::from(rest[r]) + tr);
        if let (Some(rn), Some(ns)) = (rest_normals, normals.as_deref_mut()) {
            // The blend of rotations is close to a rotation; its inverse transpose would differ
            // only by the (tiny) shear, which normalisation hides at these weights.
            ns[k] = Vec3::from(m * Vec3A::from(rn[k])).normalize_or_zero();
        }
    }
}

/// Row `r`'s linear blend of its bones' transforms: the blended rotation matrices (near a
/// rotation, not one) and translations.
pub fn blended_transform(weights: &SkinWeights, r: usize, t: &BoneTransforms) -> (Mat3A, Vec3A) {
    let (a, b) = (weights.offsets[r] as usize, weights.offsets[r + 1] as usize);
    let mut m = Mat3A::ZERO;
    let mut tr = Vec3A::ZERO;
    for i in a..b {
        let w = weights.weights[i];
        let bone = weights.bones[i] as usize;
        m += t.matrices[bone] * w;
        tr += t.translations[bone] * w;
    }
    (m, tr)
}

/// Dual-quaternion skinning of the same rows (Kavan et al. 2007).
pub fn skin_dual_quaternion(
    rest: &[Vec3],
    weights: &SkinWeights,
    first: usize,
    t: &BoneTransforms,
    out: &mut [Vec3],
) {
    // Dual part of each bone: 0.5 * translation * rotation.
    let duals: Vec<Quat> = t
        .rotations
        .iter()
        .zip(&t.translations)
        .map(|(r, tr)| Quat::from_xyzw(tr.x, tr.y, tr.z, 0.0) * *r * 0.5)
        .collect();
    for (k, o) in out.iter_mut().enumerate() {
        let r = first + k;
        let (a, b) = (weights.offsets[r] as usize, weights.offsets[r + 1] as usize);
        let pivot = t.rotations[weights.bones[a] as usize];
        let mut real = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        let mut dual = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        for i in a..b {
            let bone = weights.bones[i] as usize;
            // Blend in the hemisphere of the dominant bone.
            let w = weights.weights[i] * t.rotations[bone].dot(pivot).signum();
            real += t.rotations[bone] * w;
            dual += duals[bone] * w;
        }
        let len = real.length();
        let (real, dual) = (real / len, dual / len);
        let tr = (dual * 2.0) * real.conjugate();
        *o = real * rest[r] + Vec3::new(tr.x, tr.y, tr.z);
    }
}

/// The four strongest influences of each of `rows`, renormalised: the JOINTS_0/WEIGHTS_0 of a
/// glTF skin (viewers blend four). Bones must fit a byte (the rig has 31).
pub fn top_four_influences(
    weights: &SkinWeights,
    rows: std::ops::Range<usize>,
) -> (Vec<[u8; 4]>, Vec<[f32; 4]>) {
    let mut joints = Vec::with_capacity(rows.len());
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        let (a, b) = (weights.offsets[r] as usize, weights.offsets[r + 1] as usize);
        let mut infl: Vec<(u16, f32)> = (a..b)
            .map(|i| (weights.bones[i], weights.weights[i]))
            .collect();
        infl.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
        infl.truncate(4);
        let total: f32 = infl.iter().map(|x| x.1).sum();
        let (mut j, mut w) = ([0u8; 4], [0f32; 4]);
        for (k, (bone, wt)) in infl.iter().enumerate() {
            j[k] = u8::try_from(*bone).expect("bone index fits a byte");
            w[k] = if total > 0.0 { wt / total } else { 0.0 };
        }
        if total <= 0.0 {
            w[0] = 1.0;
        }
        joints.push(j);
        out.push(w);
    }
    (joints, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Pose;

    fn two_bones() -> Skeleton {
        let heads = vec![Vec3::ZERO, Vec3::X];
        let tails = vec![Vec3::X, Vec3::new(2.0, 0.0, 0.0)];
        Skeleton {
            names: vec!["a".into(), "b".into()],
            parents: vec![None, Some(0)],
            frames: vec![Quat::IDENTITY; 2],
            heads,
            tails,
        }
    }

    fn weights() -> SkinWeights {
        // Row 0 on bone a, row 1 half and half, row 2 on bone b.
        SkinWeights {
            offsets: vec![0, 1, 3, 4],
            bones: vec![0, 0, 1, 1],
            weights: vec![1.0, 0.5, 0.5, 1.0],
        }
    }

    #[test]
    fn rest_pose_reproduces_the_rest_mesh() {
        let s = two_bones();
        let t = BoneTransforms::new(&s, &s.forward(&Pose::rest(2)));
        let rest = [
            Vec3::new(0.5, 0.1, 0.0),
            Vec3::new(1.0, 0.1, 0.0),
            Vec3::new(1.5, -0.1, 0.2),
        ];
        let mut out = [Vec3::ZERO; 3];
        skin_linear(&rest, None, &weights(), 0, &t, &mut out, None);
        let mut dq = [Vec3::ZERO; 3];
        skin_dual_quaternion(&rest, &weights(), 0, &t, &mut dq);
        for i in 0..3 {
            assert!(out[i].distance(rest[i]) < 1e-6);
            assert!(dq[i].distance(rest[i]) < 1e-6);
        }
    }

    #[test]
    fn rigid_rows_follow_their_bone_and_dqs_keeps_volume() {
        let s = two_bones();
        let mut pose = Pose::rest(2);
        pose.rotations[1] = Quat::from_rotation_x(std::f32::consts::PI * 0.9);
        let t = BoneTransforms::new(&s, &s.forward(&pose));
        let rest = [
            Vec3::new(0.5, 0.1, 0.0),
            Vec3::new(1.0, 0.1, 0.0),
            Vec3::new(1.5, 0.1, 0.0),
        ];
        let mut lbs = [Vec3::ZERO; 3];
        skin_linear(&rest, None, &weights(), 0, &t, &mut lbs, None);
        let mut dq = [Vec3::ZERO; 3];
        skin_dual_quaternion(&rest, &weights(), 0, &t, &mut dq);
        let expect2 = Vec3::X + pose.rotations[1] * Vec3::new(0.5, 0.1, 0.0);
        assert!(lbs[2].distance(expect2) < 1e-5 && dq[2].distance(expect2) < 1e-5);
        // Twisting 162 degrees: LBS collapses the half-weighted row towards the axis, DQS keeps
        // its distance 0.1 from it.
        let axis_dist = |p: Vec3| (p.y * p.y + p.z * p.z).sqrt();
        assert!(axis_dist(lbs[1]) < 0.02);
        assert!((axis_dist(dq[1]) - 0.1).abs() < 1e-4);
    }
}
