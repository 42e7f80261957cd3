//! The one loop that drives garments with a body in motion, shared by the clip simulation
//! ([`simulate_clip`](crate::sim::simulate_clip), the dataset), the outfit simulation
//! ([`simulate_outfit`](crate::sim::simulate_outfit)) and the runtime's simulated deformer:
//! settle (drape in the rest pose, blend to the first pose), then steps of at most about
//! `max_step_s` through the source frames, each checked for a joint jump before it and for
//! divergence after it. A body's garments share each step's posed body and collider; layered,
//! inner garments step first and outer ones collide with them too.

use crate::body::{BodyModel, MeshId, PosedBody, ShapedBody, SkinningMethod};
use crate::garment::PreparedGarment;
use crate::motion::RetargetedClip;
use crate::rig::Pose;
use crate::rig::{PosedSkeleton, RootFrame};
use crate::sim::{Collider, DriveParams, GarmentSim, MeshCollider};
use crate::sim::{GarmentSurfaceCollider, outward_winding};
use crate::{Error, Result};
use glam::Vec3;

/// A joint moving further than this between two source frames is a broken pose stream.
pub const MAX_JOINT_JUMP_M: f32 = 0.5;
/// More than this fraction of a garment's vertices inside the body in an output frame means
/// the garment could not be kept out of it (a failed push-out, tunnelling): the sequence is
/// refused rather than stored.
pub const MAX_PENETRATION: f32 = 0.05;

/// What a body's garments collide with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Collisions {
    /// The body only (each garment on its own; the runtime separates layers afterwards).
    Body,
    /// The body and the garments under it, inner first (an outfit simulated in layers:
    /// `garment::layer_ranks`).
    Layered,
}

/// The body of one step in its root frame, shared by all its garments.
#[derive(Debug, Clone)]
pub struct BodyStep {
    /// The posed body as a collider, root frame.
    pub collider: MeshCollider,
    /// The root frame of the pose.
    pub root: RootFrame,
    skeleton: PosedSkeleton,
}

impl BodyStep {
    /// The step's body from a body already posed.
    pub fn of(model: &BodyModel, posed: &PosedBody) -> Self {
        let (root, skeleton) = (posed.root, posed.skeleton.clone());
        let local: Vec<Vec3> = posed
            .mesh_positions(model, MeshId::Body)
            .iter()
            .map(|p| root.point_to_root(*p))
            .collect();
        let collider = MeshCollider::new(&local, &model.mesh(MeshId::Body).triangles);
        BodyStep {
            collider,
            root,
            skeleton,
        }
    }

    /// The step's body in `pose`.
    pub fn at(model: &BodyModel, body: &ShapedBody, pose: &Pose) -> Result<Self> {
        Ok(Self::of(model, &body.pose(pose, SkinningMethod::Linear)?))
    }

    /// The attachments' targets of `prep`: the skinned garment in the root frame.
    pub fn targets(&self, prep: &PreparedGarment, body: &ShapedBody) -> Vec<Vec3> {
        prep.skinned(body, &self.skeleton)
            .into_iter()
            .map(|p| self.root.point_to_root(p))
            .collect()
    }

    /// Root-frame points in the world frame.
    pub fn to_world(&self, points: &[Vec3]) -> Vec<Vec3> {
        points
            .iter()
            .map(|p| self.root.point_to_world(*p))
            .collect()
    }
}

/// The layering of an outfit: the order garments step in and the surfaces they collide with.
#[derive(Debug, Clone)]
struct Layers {
    /// Each garment's outward winding sign.
    outward: Vec<f32>,
    /// Garment indices, inner first.
    order: Vec<usize>,
    /// The surfaces of `order[..n - 1]` after the last step (the outermost covers nothing),
    /// built once each as its garment is stepped; garment `order[i]` collides with `[..i]`.
    surfaces: Vec<GarmentSurfaceCollider>,
}

/// A body's garments in motion: their cloths and the pose they are at.
#[derive(Debug)]
pub struct GarmentStepper<'a> {
    preps: Vec<&'a PreparedGarment>,
    sims: Vec<GarmentSim>,
    layers: Option<Layers>,
    pose: Pose,
    /// Why each garment stopped, when faults are isolated.
    faults: Vec<Option<Error>>,
    /// Whether a garment that diverges stops alone and the others go on (else the step fails).
    isolate_faults: bool,
}

impl<'a> GarmentStepper<'a> {
    /// The garments `preps` of one body in their rest shapes, in the rest pose.
    pub fn new(
        preps: Vec<&'a PreparedGarment>,
        params: &DriveParams,
        collisions: Collisions,
        model: &BodyModel,
        body: &ShapedBody,
    ) -> Self {
        let sims = preps.iter().map(|p| GarmentSim::new(p, params)).collect();
        let layers = (collisions == Collisions::Layered).then(|| {
            let rest_body = MeshCollider::new(
                body.mesh_rest(MeshId::Body),
                &model.mesh(MeshId::Body).triangles,
            );
            let ranks = crate::garment::layer_ranks(&preps);
            let mut order: Vec<usize> = (0..preps.len()).collect();
            order.sort_by_key(|&i| ranks[i]);
            Layers {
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
            }
        });
        GarmentStepper {
            preps,
            sims,
            layers,
            pose: Pose::rest(body.skeleton.len()),
            faults: Vec::new(),
            isolate_faults: false,
        }
    }

    /// Garments stepped before, at `pose`, each on its own against the body, a garment that
    /// diverges faulted alone (the runtime keeps them between frames).
    pub fn resume(preps: Vec<&'a PreparedGarment>, sims: Vec<GarmentSim>, pose: Pose) -> Self {
        assert_eq!(preps.len(), sims.len(), "a simulation a garment");
        GarmentStepper {
            faults: (0..sims.len()).map(|_| None).collect(),
            isolate_faults: true,
            preps,
            sims,
            layers: None,
            pose,
        }
    }

    /// Each garment's simulation in the order given, or why it stopped (faults isolated by
    /// [`GarmentStepper::resume`]).
    pub fn into_sims(self) -> Vec<Result<GarmentSim>> {
        let mut faults = self.faults.into_iter();
        self.sims
            .into_iter()
            .map(|sim| faults.next().flatten().map_or(Ok(sim), Err))
            .collect()
    }

    /// The simulation settings (those of the first garment; a body's garments share them).
    pub fn params(&self) -> &DriveParams {
        self.sims[0].params()
    }

    /// Garment `k`'s particles, root frame.
    pub fn positions(&self, k: usize) -> &[Vec3] {
        self.sims[k].positions()
    }

    /// Drapes in the rest pose for the settings' `drape_s`, then blends from the rest pose to
    /// `first` over `blend_s`, in steps of `dt` (in parts of about `max_step_s`); the garments
    /// are then at `first`.
    pub fn settle(
        &mut self,
        model: &BodyModel,
        body: &ShapedBody,
        first: &Pose,
        dt: f32,
    ) -> Result<()> {
        let params = *self.params();
        let dt = dt / params.parts_of_step(dt) as f32;
        let rest_pose = Pose::rest(body.skeleton.len());
        let rest = BodyStep::at(model, body, &rest_pose)?;
        for _ in 0..(params.drape_s / dt).ceil() as usize {
            self.step_body(&rest, body, dt)?;
        }
        let blend = (params.blend_s / dt).ceil() as usize;
        for k in 0..blend {
            let pose = rest_pose.interpolate(first, (k + 1) as f32 / blend as f32);
            self.step_body(&BodyStep::at(model, body, &pose)?, body, dt)?;
        }
        self.pose = first.clone();
        Ok(())
    }

    /// One step of `dt` to `pose` (source frame `frame`, named in errors): refused when a joint
    /// jumps more than [`MAX_JOINT_JUMP_M`] from the current pose, an error when a garment
    /// diverges. Returns the step's body.
    pub fn step_to(
        &mut self,
        model: &BodyModel,
        body: &ShapedBody,
        pose: &Pose,
        dt: f32,
        frame: Option<usize>,
    ) -> Result<BodyStep> {
        check_continuity(body, &self.pose, pose, frame)?;
        let step = BodyStep::at(model, body, pose)?;
        self.step_body(&step, body, dt)
            .map_err(|e| at_frame(e, frame))?;
        self.pose = pose.clone();
        Ok(step)
    }

    /// Steps through the source frames `frames` of `clip` (at least one), each with
    /// [`GarmentStepper::step_to`]. Returns the last step's body.
    pub fn step_through(
        &mut self,
        model: &BodyModel,
        body: &ShapedBody,
        clip: &RetargetedClip,
        frames: std::ops::Range<usize>,
    ) -> Result<BodyStep> {
        // A source frame longer than the settings' `max_step_s` (60 fps clips) is stepped in
        // parts, as `replay_to` does: a limb that moves a whole 1/60 s at once can land past
        // the middle of the cloth around it and push it out on the far side (a leg out of its
        // trouser leg in a jog, BENCHMARKS.md, thirty-first session).
        let mut last = None;
        for src in frames {
            let pose = &clip.poses[src];
            let h = self.step_towards(model, body, pose, clip.frame_time, Some(src))?;
            last = Some(self.step_to(model, body, pose, h, Some(src))?);
        }
        last.ok_or_else(|| Error::InvalidArgument("no source frame to step through".into()))
    }

    /// Replays the motion from the current pose to `pose` (posed as `posed`) over `dt` seconds
    /// in steps of about the settings' `max_step_s` (poses interpolated), so a fast limb does
    /// not jump a whole runtime frame at once through the cloth. Returns the last step's body.
    pub fn replay_to(
        &mut self,
        model: &BodyModel,
        body: &ShapedBody,
        pose: &Pose,
        posed: &PosedBody,
        dt: f32,
    ) -> Result<BodyStep> {
        let h = self.step_towards(model, body, pose, dt, None)?;
        check_continuity(body, &self.pose, pose, None)?;
        let step = BodyStep::of(model, posed);
        self.step_body(&step, body, h)?;
        self.pose = pose.clone();
        Ok(step)
    }

    /// The first steps of a move from the current pose to `pose` over `dt` seconds in parts of
    /// about `max_step_s`: every part but the last, poses interpolated. Returns the length of a
    /// part, which the caller's last step (to `pose` itself) takes.
    fn step_towards(
        &mut self,
        model: &BodyModel,
        body: &ShapedBody,
        pose: &Pose,
        dt: f32,
        frame: Option<usize>,
    ) -> Result<f32> {
        let parts = self.params().parts_of_step(dt);
        let h = dt / parts as f32;
        let from = self.pose.clone();
        for k in 1..parts {
            let between = from.interpolate(pose, k as f32 / parts as f32);
            self.step_to(model, body, &between, h, frame)?;
        }
        Ok(h)
    }

    /// Steps every garment once against `step`'s body (and, layered, the garments under it).
    fn step_body(&mut self, step: &BodyStep, body: &ShapedBody, dt: f32) -> Result<()> {
        let Some(layers) = &mut self.layers else {
            for (k, (sim, prep)) in self.sims.iter_mut().zip(&self.preps).enumerate() {
                if !self.isolate_faults {
                    sim.step(dt, &step.collider, &step.targets(prep, body))?;
                } else if self.faults[k].is_none()
                    && let Err(e) = sim.step(dt, &step.collider, &step.targets(prep, body))
                {
                    self.faults[k] = Some(e);
                }
            }
            return Ok(());
        };
        layers.surfaces.clear();
        for oi in 0..layers.order.len() {
            let k = layers.order[oi];
            let mut colliders: Vec<&dyn Collider> = vec![&step.collider];
            colliders.extend(layers.surfaces.iter().map(|c| c as &dyn Collider));
            self.sims[k].step_colliders(dt, &colliders, &step.targets(self.preps[k], body))?;
            if oi + 1 < layers.order.len() {
                layers.surfaces.push(GarmentSurfaceCollider::outside_body(
                    self.sims[k].positions(),
                    &self.preps[k].garment.triangles,
                    layers.outward[k],
                    &step.collider,
                ));
            }
        }
        Ok(())
    }

    /// Penetration and stretch of each garment against `step`'s body, refused (naming source
    /// frame `frame`) when more than [`MAX_PENETRATION`] of a garment is inside the body.
    pub fn measure(&self, step: &BodyStep, frame: usize) -> Result<Vec<crate::sim::ClothMeasure>> {
        self.measure_each(step, Some(frame)).into_iter().collect()
    }

    /// [`GarmentStepper::measure`] one garment at a time, so that one garment pushed into the
    /// body is refused alone (the runtime faults it and keeps the others); `frame` is the
    /// source frame the refusal names, if there is one.
    pub fn measure_each(
        &self,
        step: &BodyStep,
        frame: Option<usize>,
    ) -> Vec<Result<crate::sim::ClothMeasure>> {
        self.sims
            .iter()
            .zip(&self.preps)
            .map(|(sim, prep)| {
                let m = sim.measure(&step.collider);
                check_penetration(&prep.garment.name, m.penetration, frame)?;
                Ok(m)
            })
            .collect()
    }

    /// Fraction of garment `k`'s vertices under the garments inner to it, after a layered step
    /// (0 without layers and for the innermost).
    pub fn layer_penetration(&self, k: usize) -> f32 {
        let Some(layers) = &self.layers else {
            return 0.0;
        };
        let inner = layers
            .order
            .iter()
            .position(|&i| i == k)
            .expect("a garment");
        let under = &layers.surfaces[..inner];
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

/// A simulation error at source frame `frame`.
fn at_frame(e: Error, frame: Option<usize>) -> Error {
    match e {
        Error::Diverged {
            garment,
            frame: None,
            reason,
        } => Error::Diverged {
            garment,
            frame,
            reason,
        },
        other => other,
    }
}

/// Refuses a frame with more than [`MAX_PENETRATION`] of the garment inside the body.
fn check_penetration(garment: &str, penetration: f32, frame: Option<usize>) -> Result<()> {
    if penetration > MAX_PENETRATION {
        return Err(Error::InvalidPose {
            frame,
            message: format!(
                "{:.1} % of {garment} is inside the body (more than {:.0} %): it cannot be kept out",
                penetration * 100.0,
                MAX_PENETRATION * 100.0
            ),
        });
    }
    Ok(())
}

/// Refuses a pose stream whose joints jump between consecutive frames (a metre in 1/120 s is
/// not motion capture, it is a cut or a glitch). Joints are compared in each pose's root frame,
/// where the cloth is simulated: a jump of the root alone (a looping clip starting over, a
/// character placed elsewhere) does not reach the cloth.
fn check_continuity(body: &ShapedBody, a: &Pose, b: &Pose, frame: Option<usize>) -> Result<()> {
    let (pa, pb) = (body.skeleton.forward(a), body.skeleton.forward(b));
    let (ra, rb) = (
        RootFrame::of(&body.skeleton, &pa),
        RootFrame::of(&body.skeleton, &pb),
    );
    let jump = pa
        .heads
        .iter()
        .zip(&pb.heads)
        .map(|(x, y)| ra.point_to_root(*x).distance(rb.point_to_root(*y)))
        .fold(0.0f32, f32::max);
    if jump > MAX_JOINT_JUMP_M {
        return Err(Error::InvalidPose {
            frame,
            message: format!("a joint jumps {jump:.2} m from the previous frame"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_with_too_much_of_the_garment_inside_is_refused_with_its_frame() {
        assert!(check_penetration("shirt", 0.01, Some(3)).is_ok());
        assert!(check_penetration("shirt", 0.2, None).is_err());
        match check_penetration("shirt", 0.2, Some(7)) {
            Err(Error::InvalidPose {
                frame: Some(7),
                message,
            }) => assert!(
                message.contains("20.0 % of shirt is inside the body"),
                "{message}"
            ),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_divergence_takes_the_frame_of_its_step() {
        let e = Error::Diverged {
            garment: "shirt".into(),
            frame: None,
            reason: crate::Divergence::TooFast { speed_m_s: 80.0 },
        };
        let e = at_frame(e, Some(12));
        assert_eq!(
            e.to_string(),
            "simulation of shirt at frame 12 is unstable: a particle moves at 80 m/s"
        );
        assert_eq!(
            e.offset_frames(1).to_string(),
            "simulation of shirt at frame 13 is unstable: a particle moves at 80 m/s"
        );
    }
}
