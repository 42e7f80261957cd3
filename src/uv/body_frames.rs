//! The body's local frames as a map: per texel, the rotation that linear blend skinning gives
//! the body surface there (the blend of its bones' rotations, made orthonormal), in the root
//! frame. A network may predict the cloth's residual over skinning in these frames, so that a
//! fold or an offset that rides with a limb reads the same whichever way the limb points.

use crate::body::{BodyModel, BoneTransforms, MeshId, PosedBody, ShapedBody, blended_transform};
use crate::uv::BodyUvRaster;
use glam::{Mat3, Vec3};

impl BodyUvRaster {
    /// Per texel `[R * R]`, the root-frame rotation from the rest pose to `posed` of the body
    /// surface there (`body` is the shaped body `posed` was made from). Texels off the chart
    /// hold the identity.
    pub fn render_frames(
        &self,
        model: &BodyModel,
        body: &ShapedBody,
        posed: &PosedBody,
    ) -> Vec<Mat3> {
        let vertex = vertex_rotations(model, body, posed);
        let mut out = vec![Mat3::IDENTITY; self.plan.res * self.plan.res];
        for s in &self.plan.samples {
            let [a, b, c] = self.corners[s.triangle as usize].map(|i| i as usize);
            let w = s.bary;
            let m = vertex[a] * w.x + vertex[b] * w.y + vertex[c] * w.z;
            out[s.texel as usize] = orthonormal(m);
        }
        out
    }
}

/// Each body-mesh vertex's blend of its bones' rotations (linear blend skinning's linear
/// part), in the root frame; near a rotation, not one.
fn vertex_rotations(model: &BodyModel, body: &ShapedBody, posed: &PosedBody) -> Vec<Mat3> {
    let t = BoneTransforms::new(&body.skeleton, &posed.skeleton);
    let weights = &model.bundle().skin;
    let mesh = model.mesh(MeshId::Body);
    let to_root = Mat3::from_quat(posed.root.heading.inverse());
    (0..mesh.row_count as usize)
        .map(|k| {
            to_root * Mat3::from(blended_transform(weights, mesh.row_start as usize + k, &t).0)
        })
        .collect()
}

/// The rotation nearest in spirit to `m` by Gram–Schmidt on its first two columns (the
/// identity when they are degenerate).
fn orthonormal(m: Mat3) -> Mat3 {
    let x = m.x_axis.normalize_or_zero();
    let y = (m.y_axis - x * x.dot(m.y_axis)).normalize_or_zero();
    if x == Vec3::ZERO || y == Vec3::ZERO {
        return Mat3::IDENTITY;
    }
    Mat3::from_cols(x, y, x.cross(y))
}

/// Rotates a planar `[3, R, R]` map texel by texel by `frames` (`[R * R]`): into them
/// (`Rᵀ v`, root frame to local) when `into`, else out of them (`R v`, local to root).
pub fn rotate_by_frames(map: &mut [f32], frames: &[Mat3], into: bool) {
    let n = frames.len();
    debug_assert_eq!(map.len(), 3 * n);
    for (t, r) in frames.iter().enumerate() {
        let v = Vec3::new(map[t], map[n + t], map[2 * n + t]);
        let w = if into { r.transpose() * v } else { *r * v };
        map[t] = w.x;
        map[n + t] = w.y;
        map[2 * n + t] = w.z;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    #[test]
    fn orthonormal_keeps_a_rotation_and_mends_a_blend() {
        let r = Mat3::from_quat(Quat::from_rotation_x(0.7));
        assert!(orthonormal(r).abs_diff_eq(r, 1e-6));
        // The blend of two rotations is shorter than a rotation; made orthonormal it is one,
        // between them.
        let (a, b) = (Quat::from_rotation_z(0.0), Quat::from_rotation_z(1.0));
        let blend = Mat3::from_quat(a) * 0.5 + Mat3::from_quat(b) * 0.5;
        let o = orthonormal(blend);
        assert!(o.abs_diff_eq(Mat3::from_quat(Quat::from_rotation_z(0.5)), 1e-5));
        assert!((o.determinant() - 1.0).abs() < 1e-5);
        assert_eq!(orthonormal(Mat3::ZERO), Mat3::IDENTITY);
    }

    #[test]
    fn rotating_into_the_frames_and_out_again_is_the_identity() {
        let frames = vec![
            Mat3::from_quat(Quat::from_rotation_y(1.2)),
            Mat3::IDENTITY,
            Mat3::from_quat(Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.4, 2.0)),
            Mat3::from_quat(Quat::from_rotation_x(-0.5)),
        ];
        let map: Vec<f32> = (0..12).map(|i| i as f32 * 0.37 - 2.0).collect();
        let mut m = map.clone();
        rotate_by_frames(&mut m, &frames, true);
        // Texel 0 rotated about +Y by 1.2: v's x and z mix, y stays.
        let v = Vec3::new(map[0], map[4], map[8]);
        let local = frames[0].transpose() * v;
        assert!((m[0] - local.x).abs() < 1e-6 && (m[8] - local.z).abs() < 1e-6);
        assert_eq!((m[1], m[5], m[9]), (map[1], map[5], map[9]));
        rotate_by_frames(&mut m, &frames, false);
        for (a, b) in m.iter().zip(&map) {
            assert!((a - b).abs() < 1e-5, "{a} {b}");
        }
    }
}
