//! Samples for the PointNet baseline of AnimNet's comparison (the paper's Sec. 9): the same
//! (sequence, frame) entries as AnimNet's, as point sets instead of maps. Each garment vertex
//! is a point with its rest position, its posed body sub-vertex and its skinned offset (both
//! in the root frame); the posed body is a fixed subset of its vertices with their normals.
//! The target is the simulated offset per vertex. Body-UV garments, as AnimNet's samples.

use crate::body::{MeshId, SkinningMethod};
use crate::dataset::Sequence;
use crate::dataset::{AnimDataset, AnimLayout, SHIFT_SCALE_M};
use crate::{Error, Result};
use glam::Vec3;

/// Features of a garment point: rest position (3), posed body sub-vertex (3), skinned offset
/// (3, [`SHIFT_SCALE_M`] units).
pub const GARMENT_POINT_FEATURES: usize = 9;
/// Features of a body point: root-frame position (3) and normal (3).
pub const BODY_POINT_FEATURES: usize = 6;
/// Body points a sample: every `k`-th body vertex, `k` chosen to give about this many.
pub const BODY_POINTS: usize = 1024;

/// One point sample, row-major `[points, features]`.
#[derive(Debug, Clone, PartialEq)]
pub struct PointSample {
    /// Garment points `[N, GARMENT_POINT_FEATURES]`.
    pub garment: Vec<f32>,
    /// Body points `[BODY_POINTS, BODY_POINT_FEATURES]`.
    pub body: Vec<f32>,
    /// Simulated offsets `[N, 3]`, [`SHIFT_SCALE_M`] units (empty in the runtime).
    pub target: Vec<f32>,
    /// The garment vertex of each point.
    pub vertices: Vec<u32>,
}

impl PointSample {
    /// Garment points.
    pub fn points(&self) -> usize {
        self.vertices.len()
    }
}

/// Body-mesh vertices the body points are taken at: every `k`-th, [`BODY_POINTS`] of them.
pub fn body_point_vertices(body_vertices: usize) -> Vec<u32> {
    let k = (body_vertices / BODY_POINTS).max(1);
    (0..BODY_POINTS)
        .map(|i| ((i * k).min(body_vertices.saturating_sub(1))) as u32)
        .collect()
}

impl AnimDataset<'_> {
    /// The point sample of frame `frame` of `seq` (its garment prepared), over the garment
    /// vertices `vertices` (all of them for `None`: training takes a seeded subset).
    pub fn point_sample(
        &self,
        seq: &Sequence,
        frame: usize,
        vertices: Option<&[u32]>,
    ) -> Result<PointSample> {
        let pose = seq.poses.get(frame).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "the sequence has {} frames, not {}",
                seq.poses.len(),
                frame + 1
            ))
        })?;
        let garment = self.prepared(seq.garment).ok_or_else(|| {
            Error::InvalidArgument(format!("garment {} is not prepared", seq.garment))
        })?;
        let (_, body, _) = &self.bodies[garment.body];
        let posed = body.pose(pose, SkinningMethod::Linear)?;
        let prep = &garment.prep;
        let skeleton = &posed.skeleton;
        let layout = garment.maps.layout();
        if !matches!(layout, AnimLayout::Body(_)) {
            return Err(Error::InvalidArgument(format!(
                "garment {}: point samples are of body-UV garments",
                seq.garment
            )));
        }
        let skinned = layout.values(
            self.body_model(),
            &posed,
            prep,
            &prep.skinned(body, skeleton),
        );
        let all: Vec<u32>;
        let vertices = match vertices {
            Some(v) => v,
            None => {
                all = (0..prep.rest.len() as u32).collect();
                &all
            }
        };
        let mut sample = point_features(self.body_model(), &posed, prep, &skinned, vertices);
        sample.target = Vec::with_capacity(3 * vertices.len());
        for &v in vertices {
            let o = seq.offsets[frame][v as usize] / SHIFT_SCALE_M;
            sample.target.extend([o.x, o.y, o.z]);
        }
        Ok(sample)
    }
}

/// The point features of `prep` on `posed` whose skinned root-frame offsets are `skinned`, at
/// `vertices` (no target): what the runtime has.
pub fn point_features(
    model: &crate::body::BodyModel,
    posed: &crate::body::PosedBody,
    prep: &crate::garment::PreparedGarment,
    skinned: &[Vec3],
    vertices: &[u32],
) -> PointSample {
    let rf = posed.root;
    let tris = &model.mesh(MeshId::Body).triangles;
    let pb = posed.mesh_positions(model, MeshId::Body);
    let rest_root = rf.rest_root;
    let mut garment = Vec::with_capacity(GARMENT_POINT_FEATURES * vertices.len());
    for &v in vertices {
        let v = v as usize;
        let c = &prep.correspondences[v];
        let [a, b, d] = tris[c.triangle as usize].map(|i| pb[i as usize]);
        let anchor = rf.point_to_root(a * c.bary.x + b * c.bary.y + d * c.bary.z) - rest_root;
        let rest = prep.rest[v] - rest_root;
        let s = skinned[v] / SHIFT_SCALE_M;
        garment.extend([
            rest.x, rest.y, rest.z, anchor.x, anchor.y, anchor.z, s.x, s.y, s.z,
        ]);
    }
    let mut body = Vec::with_capacity(BODY_POINT_FEATURES * BODY_POINTS);
    for i in body_point_vertices(pb.len()) {
        let p = rf.point_to_root(pb[i as usize]) - rest_root;
        let n = rf.dir_to_root(posed.body_normals[i as usize]);
        body.extend([p.x, p.y, p.z, n.x, n.y, n.z]);
    }
    PointSample {
        garment,
        body,
        target: Vec::new(),
        vertices: vertices.to_vec(),
    }
}

/// Per-vertex root-frame offsets from a residual point network's output `pred` (`[N, 3]` over
/// every vertex, [`SHIFT_SCALE_M`] units): each vertex's skinned offset plus its correction.
pub fn point_offsets(skinned: &[Vec3], pred: &[f32]) -> Vec<Vec3> {
    skinned
        .iter()
        .zip(pred.chunks_exact(3))
        .map(|(s, p)| *s + Vec3::new(p[0], p[1], p[2]) * SHIFT_SCALE_M)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_points_spread_over_the_mesh_and_stay_in_it() {
        let v = body_point_vertices(13380);
        assert_eq!(v.len(), BODY_POINTS);
        assert_eq!(v[1] - v[0], 13);
        assert!(v.iter().all(|&i| i < 13380));
        let few = body_point_vertices(10);
        assert_eq!(few.len(), BODY_POINTS);
        assert!(few.iter().all(|&i| i < 10));
    }

    #[test]
    fn offsets_add_the_scaled_correction_to_the_skinned_offsets() {
        let s = [Vec3::X, Vec3::Y];
        let o = point_offsets(&s, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        assert_eq!(o[0], Vec3::X);
        assert!((o[1] - (Vec3::Y + Vec3::X * SHIFT_SCALE_M)).length() < 1e-7);
    }
}
