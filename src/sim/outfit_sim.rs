//! An outfit's garments simulated together: inner garments first each step, and every garment
//! collides with the body and with the current surfaces of the garments under it, where those
//! are outside the body (upper over lower, overalls over the T-shirt:
//! `GarmentKind::layer_rank`). Each output frame reports, per garment, body penetration,
//! stretch, and the fraction of its vertices under an inner garment (garment-garment
//! penetration).

use crate::body::{BodyModel, MeshId, RootFrame, ShapedBody, SkinningMethod};
use crate::garment::library::PreparedGarment;
use crate::motion::{Pose, RetargetedClip};
use crate::sim::drive::{DriveParams, check_continuity, check_penetration};
use crate::sim::garment_collider::{GarmentSurfaceCollider, outward_winding};
use crate::sim::garment_sim::{ClothMeasure, GarmentSim, root_frame_body_collider};
use crate::sim::{Collider, MeshCollider};
use crate::{Error, Result};
use glam::Vec3;

/// One output frame of an outfit, garments in the order given to [`simulate_outfit`].
#[derive(Debug, Clone)]
pub struct OutfitFrame {
    /// Each garment's vertices, world frame.
    pub garments: Vec<Vec<Vec3>>,
    /// The pose of this frame.
    pub pose: Pose,
    /// Each garment's penetration and stretch.
    pub measures: Vec<ClothMeasure>,
    /// Fraction of each garment's vertices under a garment inner to it (0 for the innermost).
    pub layer_penetration: Vec<f32>,
}

/// The body collider and each garment's attachment targets for `pose`, in the root frame.
fn outfit_inputs(
    preps: &[&PreparedGarment],
    model: &BodyModel,
    body: &ShapedBody,
    pose: &Pose,
) -> Result<(MeshCollider, Vec<Vec<Vec3>>, RootFrame)> {
    let posed = body.pose(pose, SkinningMethod::Linear)?;
    let rf = posed.root.expect("a posed body has its root frame");
    let skeleton = posed
        .skeleton
        .as_ref()
        .expect("a posed body has its skeleton");
    let collider = root_frame_body_collider(model, &posed, &rf);
    let targets = preps
        .iter()
        .map(|p| {
            p.skinned(body, skeleton)
                .into_iter()
                .map(|x| rf.point_to_root(x))
                .collect()
        })
        .collect();
    Ok((collider, targets, rf))
}

/// The layered state: one simulation a garment, stepped inner to outer.
struct Layered<'a> {
    preps: Vec<&'a PreparedGarment>,
    sims: Vec<GarmentSim>,
    outward: Vec<f32>,
    /// Garment indices, inner first.
    order: Vec<usize>,
    /// The surfaces of `order[..n - 1]` after the last step (the outermost covers nothing),
    /// built once each as its garment is stepped; garment `order[i]` collides with `[..i]`.
    surfaces: Vec<GarmentSurfaceCollider>,
}

impl Layered<'_> {
    fn step(&mut self, dt: f32, body: &MeshCollider, targets: &[Vec<Vec3>]) -> Result<()> {
        self.surfaces.clear();
        for oi in 0..self.order.len() {
            let k = self.order[oi];
            let mut colliders: Vec<&dyn Collider> = vec![body];
            colliders.extend(self.surfaces.iter().map(|c| c as &dyn Collider));
            self.sims[k].step_colliders(dt, &colliders, &targets[k])?;
            if oi + 1 < self.order.len() {
                self.surfaces.push(GarmentSurfaceCollider::outside_body(
                    self.sims[k].positions(),
                    &self.preps[k].garment.triangles,
                    self.outward[k],
                    body,
                ));
            }
        }
        Ok(())
    }

    /// Fraction of garment `k`'s vertices under the garments inner to it, after a step.
    fn layer_penetration(&self, k: usize) -> f32 {
        let inner = self.order.iter().position(|&i| i == k).expect("a garment");
        let under = &self.surfaces[..inner];
        if under.is_empty() {
            return 0.0;
        }
        let x = self.sims[k].positions();
        let inside = x
            .iter()
            .filter(|p| {
                under
                    .iter()
                    .any(|c| c.signed_distance(**p).is_some_and(|(d, _, _)| d < 0.0))
            })
            .count();
        inside as f32 / x.len().max(1) as f32
    }
}

/// Simulates the garments `preps` of one outfit together on `body` through the first `frames`
/// output frames of `clip` (the driving of `drive::simulate_clip`, layered).
pub fn simulate_outfit(
    preps: &[&PreparedGarment],
    model: &BodyModel,
    body: &ShapedBody,
    clip: &RetargetedClip,
    frames: usize,
    params: &DriveParams,
) -> Result<Vec<OutfitFrame>> {
    if clip.poses.is_empty() || preps.is_empty() {
        return Err(Error::InvalidArgument(
            "an outfit simulation needs a clip with frames and a garment".into(),
        ));
    }
    let rest_body = MeshCollider::new(
        body.mesh_rest(MeshId::Body),
        &model.mesh(MeshId::Body).triangles,
    );
    let mut order: Vec<usize> = (0..preps.len()).collect();
    order.sort_by_key(|&i| (preps[i].garment.kind.layer_rank(), i));
    let mut state = Layered {
        preps: preps.to_vec(),
        sims: preps.iter().map(|p| GarmentSim::new(p, params)).collect(),
        outward: preps
            .iter()
            .map(|p| {
                outward_winding(&p.rest, &p.garment.triangles, |x| {
                    rest_body.signed_distance(x).2
                })
            })
            .collect(),
        order,
        surfaces: Vec::new(),
    };
    let dt = clip.frame_time;
    let rest_pose = Pose::rest(body.skeleton.len());
    let (collider, targets, _) = outfit_inputs(preps, model, body, &rest_pose)?;
    for _ in 0..(params.drape_s / dt).ceil() as usize {
        state.step(dt, &collider, &targets)?;
    }
    let blend = (params.blend_s / dt).ceil() as usize;
    for k in 0..blend {
        let pose = rest_pose.interpolate(&clip.poses[0], (k + 1) as f32 / blend as f32);
        let (collider, targets, _) = outfit_inputs(preps, model, body, &pose)?;
        state.step(dt, &collider, &targets)?;
    }
    let per_output = ((1.0 / params.output_fps) / dt).round().max(1.0) as usize;
    let mut out = Vec::new();
    let mut src = 0usize;
    while out.len() < frames && src < clip.poses.len() {
        let mut last = None;
        for _ in 0..per_output.min(clip.poses.len() - src) {
            if src > 0 {
                check_continuity(body, &clip.poses[src - 1], &clip.poses[src], src)?;
            }
            let (collider, targets, rf) = outfit_inputs(preps, model, body, &clip.poses[src])?;
            state.step(dt, &collider, &targets).map_err(|e| match e {
                Error::InvalidArgument(m) => Error::InvalidPose {
                    frame: Some(src),
                    message: m,
                },
                other => other,
            })?;
            last = Some((collider, rf));
            src += 1;
        }
        let (collider, rf) = last.expect("at least one step");
        let measures: Vec<ClothMeasure> = state.sims.iter().map(|s| s.measure(&collider)).collect();
        for (p, m) in preps.iter().zip(&measures) {
            check_penetration(&p.garment.name, m.penetration, src - 1)?;
        }
        out.push(OutfitFrame {
            garments: state
                .sims
                .iter()
                .map(|s| {
                    s.positions()
                        .iter()
                        .map(|p| rf.point_to_world(*p))
                        .collect()
                })
                .collect(),
            pose: clip.poses[src - 1].clone(),
            measures,
            layer_penetration: (0..preps.len())
                .map(|k| state.layer_penetration(k))
                .collect(),
        });
    }
    Ok(out)
}
