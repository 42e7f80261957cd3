//! One garment's simulation state, stepped a frame at a time: the part of the driver shared by
//! the offline clip simulation (`drive.rs`, the dataset) and the runtime's simulated deformer.
//! The cloth lives in the character's root frame (root translation and heading removed), so
//! locomotion does not fling it: only the body's motion relative to its root drives it.

use crate::body::{
    BodyModel, MeshId, PosedBody, PosedSkeleton, RootFrame, ShapedBody, SkinningMethod,
};
use crate::garment::GarmentKind;
use crate::garment::library::PreparedGarment;
use crate::motion::Pose;
use crate::sim::drive::{DriveParams, MAX_SPEED_M_S};
use crate::sim::{Attachment, Cloth, Collider, LongRange, MeshCollider};
use crate::{Error, Result};
use glam::Vec3;

/// Depth of the attached top band of a lower garment or skirt (the waistband), metres.
pub const WAISTBAND_DEPTH_M: f32 = 0.012;
/// Depth of the attached top band of a top or jumpsuit (the collar and the tops of the
/// shoulders), metres. Attached vertices follow the linear-blend-skinned garment, which strains
/// 12-17 % over the shoulders when the arms move (female_casualsuit02/upper on 01_03 frame
/// 1000+): a 5 cm band carried that strain into the cloth, a 2 cm one rests the shoulders on the
/// body and lowers the tops' stretch by about a quarter (BENCHMARKS.md).
pub const COLLAR_DEPTH_M: f32 = 0.02;

/// Vertices attached to their skinned positions: the top band of a lower garment (waistband),
/// the top band of a top or jumpsuit (collar and shoulders).
fn attached_vertices(kind: GarmentKind, rest: &[Vec3]) -> Vec<u32> {
    let top = rest.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    let band = match kind {
        GarmentKind::Lower | GarmentKind::Skirt => WAISTBAND_DEPTH_M,
        GarmentKind::Upper | GarmentKind::Jumpsuit => COLLAR_DEPTH_M,
    };
    (0..rest.len() as u32)
        .filter(|&v| rest[v as usize].y > top - band)
        .collect()
}

/// How far a garment's cloth is from where it should be, after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClothMeasure {
    /// Fraction of the particles inside the body.
    pub penetration: f32,
    /// Mean relative edge stretch weighted by rest length, Σ|l − l0| / Σ l0: the fabric's
    /// strain, whatever the mesh density. (An unweighted mean counts the sub-4 mm edges of
    /// seams, pockets and belt loops, 29 % of the edges of female_casualsuit02/lower, as much
    /// as the panels, and a 0.1 mm contact push is a 20 % strain on a 0.5 mm edge.)
    pub stretch: f32,
    /// Unweighted mean of |l − l0| / l0 over the edges, kept for comparison.
    pub stretch_per_edge: f32,
}

impl ClothMeasure {
    /// A sequence's figures from its frames': the worst penetration and the mean stretches
    /// (zeros for no frames).
    pub fn over_frames(frames: impl IntoIterator<Item = ClothMeasure>) -> ClothMeasure {
        let (mut out, mut n) = (ClothMeasure::default(), 0usize);
        for m in frames {
            out.penetration = out.penetration.max(m.penetration);
            out.stretch += m.stretch;
            out.stretch_per_edge += m.stretch_per_edge;
            n += 1;
        }
        out.stretch /= n.max(1) as f32;
        out.stretch_per_edge /= n.max(1) as f32;
        out
    }
}

/// A garment's cloth with its attachments, in the root frame.
#[derive(Debug, Clone)]
pub struct GarmentSim {
    cloth: Cloth,
    params: DriveParams,
    name: String,
}

/// The inputs of one step in the root frame: the body collider, the skinned garment (the
/// attachments' targets) and the root frame itself.
pub fn root_frame_inputs(
    prep: &PreparedGarment,
    model: &BodyModel,
    body: &ShapedBody,
    pose: &Pose,
) -> Result<(MeshCollider, Vec<Vec3>, RootFrame)> {
    let posed = body.pose(pose, SkinningMethod::Linear)?;
    Ok(root_frame_inputs_posed(prep, model, body, &posed))
}

/// The posed body as a collider in its root frame `rf`.
pub fn root_frame_body_collider(
    model: &BodyModel,
    posed: &PosedBody,
    rf: &RootFrame,
) -> MeshCollider {
    let local: Vec<Vec3> = posed
        .mesh_positions(model, MeshId::Body)
        .iter()
        .map(|p| rf.point_to_root(*p))
        .collect();
    MeshCollider::new(&local, &model.mesh(MeshId::Body).triangles)
}

/// [`root_frame_inputs`] from a body already posed (the runtime's pose update did it).
pub fn root_frame_inputs_posed(
    prep: &PreparedGarment,
    model: &BodyModel,
    body: &ShapedBody,
    posed: &PosedBody,
) -> (MeshCollider, Vec<Vec3>, RootFrame) {
    let (rf, skeleton) = match (&posed.root, &posed.skeleton) {
        (Some(rf), Some(s)) => (*rf, s.clone()),
        _ => {
            let s = body.skeleton.forward(&Pose::rest(body.skeleton.len()));
            (RootFrame::of(&body.skeleton, &s), s)
        }
    };
    let collider = root_frame_body_collider(model, posed, &rf);
    let targets = root_frame_targets(prep, body, &skeleton, &rf);
    (collider, targets, rf)
}

/// The attachments' targets of `prep` on a posed skeleton: the skinned garment in the root
/// frame `rf`.
pub fn root_frame_targets(
    prep: &PreparedGarment,
    body: &ShapedBody,
    skeleton: &PosedSkeleton,
    rf: &RootFrame,
) -> Vec<Vec3> {
    prep.skinned(body, skeleton)
        .into_iter()
        .map(|p| rf.point_to_root(p))
        .collect()
}

impl GarmentSim {
    /// The cloth of `prep` in its rest shape: top band attached, every other vertex hanging from
    /// its nearest attachment by a long-range limit 10 % past its rest distance.
    pub fn new(prep: &PreparedGarment, params: &DriveParams) -> Self {
        let mut cloth = Cloth::from_mesh(
            &prep.rest,
            &prep.garment.triangles,
            params.density,
            params.stretch_compliance,
            params.bend_stiffness,
        );
        let attached = attached_vertices(prep.garment.kind, &prep.rest);
        for &v in &attached {
            cloth.attachments.push(Attachment {
                v,
                target: prep.rest[v as usize],
                compliance: 1e-7,
            });
        }
        if !attached.is_empty() {
            for v in 0..prep.rest.len() as u32 {
                let (k, d) = attached
                    .iter()
                    .enumerate()
                    .map(|(k, &a)| (k, prep.rest[a as usize].distance(prep.rest[v as usize])))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("attachments exist");
                if d > 0.0 {
                    cloth.long_range.push(LongRange {
                        v,
                        anchor: k as u32,
                        max: d * 1.1,
                    });
                }
            }
        }
        GarmentSim {
            cloth,
            params: *params,
            name: prep.garment.name.clone(),
        }
    }

    /// Particle positions, root frame.
    pub fn positions(&self) -> &[Vec3] {
        &self.cloth.x
    }

    /// The settings.
    pub fn params(&self) -> &DriveParams {
        &self.params
    }

    /// One step of `dt` seconds (the settings' substeps) against the root-frame body collider,
    /// attachments moved to `targets` (the skinned garment, root frame). A step that diverges
    /// (NaN, or a particle faster than [`MAX_SPEED_M_S`]) is an error.
    pub fn step(&mut self, dt: f32, body: &MeshCollider, targets: &[Vec3]) -> Result<()> {
        self.step_with(dt, self.params.cloth.substeps, body, targets)
    }

    /// [`GarmentSim::step`] with `substeps` substeps.
    pub fn step_with(
        &mut self,
        dt: f32,
        substeps: usize,
        body: &MeshCollider,
        targets: &[Vec3],
    ) -> Result<()> {
        self.step_full(dt, substeps, &[body], targets)
    }

    /// [`GarmentSim::step`] against several colliders: the body and the garments under this
    /// one (an outfit simulated in layers).
    pub fn step_colliders(
        &mut self,
        dt: f32,
        colliders: &[&dyn Collider],
        targets: &[Vec3],
    ) -> Result<()> {
        self.step_full(dt, self.params.cloth.substeps, colliders, targets)
    }

    fn step_full(
        &mut self,
        dt: f32,
        substeps: usize,
        colliders: &[&dyn Collider],
        targets: &[Vec3],
    ) -> Result<()> {
        for a in self.cloth.attachments.iter_mut() {
            a.target = targets[a.v as usize];
        }
        let params = crate::sim::ClothParams {
            substeps,
            ..self.params.cloth
        };
        self.cloth.step(dt, &params, colliders);
        let fastest = self
            .cloth
            .v
            .iter()
            .map(|v| v.length())
            .fold(0.0f32, f32::max);
        if !fastest.is_finite() || self.cloth.x.iter().any(|p| !p.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "simulation of {} diverged (NaN)",
                self.name
            )));
        }
        if fastest > MAX_SPEED_M_S {
            return Err(Error::InvalidArgument(format!(
                "simulation of {} is unstable: a particle moves at {fastest:.0} m/s",
                self.name
            )));
        }
        Ok(())
    }

    /// Drapes in the rest pose for the settings' `drape_s`, then blends from the rest pose to
    /// `first` over `blend_s`, in steps of `dt`.
    pub fn settle(
        &mut self,
        prep: &PreparedGarment,
        model: &BodyModel,
        body: &ShapedBody,
        first: &Pose,
        dt: f32,
    ) -> Result<()> {
        let rest_pose = Pose::rest(body.skeleton.len());
        let (collider, targets, _) = root_frame_inputs(prep, model, body, &rest_pose)?;
        for _ in 0..(self.params.drape_s / dt).ceil() as usize {
            self.step(dt, &collider, &targets)?;
        }
        let blend = (self.params.blend_s / dt).ceil() as usize;
        for k in 0..blend {
            let pose = rest_pose.interpolate(first, (k + 1) as f32 / blend as f32);
            let (collider, targets, _) = root_frame_inputs(prep, model, body, &pose)?;
            self.step(dt, &collider, &targets)?;
        }
        Ok(())
    }

    /// Penetration and stretch of the current state against `body` (root frame).
    pub fn measure(&self, body: &MeshCollider) -> ClothMeasure {
        let x = &self.cloth.x;
        let inside = x
            .iter()
            .filter(|p| body.signed_distance(**p).0 < 0.0)
            .count();
        let (stretch, stretch_per_edge) = edge_stretch(
            self.cloth
                .distances
                .iter()
                .map(|d| (d.rest, x[d.a as usize].distance(x[d.b as usize]))),
        );
        ClothMeasure {
            penetration: inside as f32 / x.len().max(1) as f32,
            stretch,
            stretch_per_edge,
        }
    }
}

/// The stretch of edges given as (rest length, length): the mean relative change weighted by
/// rest length, Σ|l − l0| / Σ l0, and the unweighted mean of |l − l0| / l0 (zeros for none).
pub fn edge_stretch(edges: impl IntoIterator<Item = (f32, f32)>) -> (f32, f32) {
    let (mut change, mut length, mut per_edge, mut n) = (0f64, 0f64, 0f64, 0usize);
    for (l0, l) in edges {
        let dl = (l - l0).abs() as f64;
        change += dl;
        length += l0 as f64;
        per_edge += dl / l0.max(1e-9) as f64;
        n += 1;
    }
    (
        (change / length.max(1e-12)) as f32,
        (per_edge / n.max(1) as f64) as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_stretch_weights_by_rest_length() {
        // A 1 m edge 2 % long and a 1 cm edge 50 % short: by length (0.02 + 0.005) / 1.01,
        // per edge (0.02 + 0.5) / 2.
        let (by_length, per_edge) = edge_stretch([(1.0, 1.02), (0.01, 0.005)]);
        assert!((by_length - 0.025 / 1.01).abs() < 1e-6, "{by_length}");
        assert!((per_edge - 0.26).abs() < 1e-6, "{per_edge}");
        assert_eq!(edge_stretch([]), (0.0, 0.0));
    }

    #[test]
    fn a_sequence_keeps_its_worst_penetration_and_mean_stretches() {
        let frame = |penetration, stretch, stretch_per_edge| ClothMeasure {
            penetration,
            stretch,
            stretch_per_edge,
        };
        let s = ClothMeasure::over_frames([frame(0.01, 0.02, 0.04), frame(0.03, 0.04, 0.02)]);
        assert_eq!(s, frame(0.03, 0.03, 0.03));
        assert_eq!(ClothMeasure::over_frames([]), ClothMeasure::default());
    }
}
