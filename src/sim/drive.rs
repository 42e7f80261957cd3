//! Driving a garment simulation with a body in motion: fit and push out (done by the garment
//! preparation), drape in the rest pose, blend from the rest pose to the first frame, then
//! follow the clip. Waistbands, collars and shoulder straps are attached to their skinned
//! positions, and every other vertex hangs from its nearest attachment by a long-range limit.
//! The loop itself is [`GarmentStepper`]'s.

use crate::body::{BodyModel, ShapedBody};
use crate::garment::PreparedGarment;
use crate::motion::RetargetedClip;
use crate::rig::Pose;
use crate::sim::{ClothMeasure, Collisions, DriveParams, GarmentStepper};
use crate::{Error, Result};
use glam::Vec3;

/// One output frame of a garment simulation.
#[derive(Debug, Clone)]
pub struct SimFrame {
    /// Garment vertices, world frame (simulated in the root frame).
    pub garment: Vec<Vec3>,
    /// The pose of this frame.
    pub pose: Pose,
    /// Penetration and stretch of this frame.
    pub measure: ClothMeasure,
    /// Mean distance from the linear-blend-skinned garment (through its binding) to the
    /// simulated one, metres: the fidelity of the game-engine baseline.
    pub skinned_error: f32,
}

/// Simulates `prep` on `body` through the first `frames` output frames of `clip`. A pose
/// stream with a jump, or a simulation that diverges, is an error naming the source frame.
pub fn simulate_clip(
    prep: &PreparedGarment,
    model: &BodyModel,
    body: &ShapedBody,
    clip: &RetargetedClip,
    frames: usize,
    params: &DriveParams,
) -> Result<Vec<SimFrame>> {
    if clip.poses.is_empty() {
        return Err(Error::InvalidArgument("the clip has no frames".into()));
    }
    let mut sim = GarmentStepper::new(vec![prep], params, Collisions::Body, model, body);
    let dt_src = clip.frame_time;
    sim.settle(model, body, &clip.poses[0], dt_src)?;
    let per_output = params.source_frames_per_output(dt_src);
    let mut out = Vec::new();
    let mut src = 0usize;
    while out.len() < frames && src < clip.poses.len() {
        let end = (src + per_output).min(clip.poses.len());
        let step = sim.step_through(model, body, clip, src..end)?;
        src = end;
        let measure = sim.measure(&step, src - 1)?[0];
        let garment = step.to_world(sim.positions(0));
        let pose = clip.poses[src - 1].clone();
        let (_, skinned_error) =
            prep.skinned_baseline(body, &body.skeleton.forward(&pose), &garment);
        out.push(SimFrame {
            garment,
            pose,
            measure,
            skinned_error,
        });
    }
    Ok(out)
}
