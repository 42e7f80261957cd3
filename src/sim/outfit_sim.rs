//! An outfit's garments simulated together: inner garments first each step, and every garment
//! collides with the body and with the current surfaces of the garments under it, where those
//! are outside the body (upper over lower, overalls over the T-shirt:
//! `garment::layer_ranks`). Each output frame reports, per garment, body penetration,
//! stretch, and the fraction of its vertices under an inner garment (garment-garment
//! penetration).

use crate::body::{BodyModel, ShapedBody};
use crate::garment::PreparedGarment;
use crate::motion::RetargetedClip;
use crate::rig::Pose;
use crate::sim::{ClothMeasure, Collisions, DriveParams, GarmentStepper};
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

/// Simulates the garments `preps` of one outfit together on `body` through the first `frames`
/// output frames of `clip` (the driving of [`simulate_clip`](crate::sim::simulate_clip), layered).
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
    let mut state = GarmentStepper::new(preps.to_vec(), params, Collisions::Layered, model, body);
    let dt = clip.frame_time;
    state.settle(model, body, &clip.poses[0], dt)?;
    let per_output = params.source_frames_per_output(dt);
    let mut out = Vec::new();
    let mut src = 0usize;
    while out.len() < frames && src < clip.poses.len() {
        let end = (src + per_output).min(clip.poses.len());
        let step = state.step_through(model, body, clip, src..end)?;
        src = end;
        out.push(OutfitFrame {
            garments: (0..preps.len())
                .map(|k| step.to_world(state.positions(k)))
                .collect(),
            pose: clip.poses[src - 1].clone(),
            measures: state.measure(&step, src - 1)?,
            layer_penetration: (0..preps.len())
                .map(|k| state.layer_penetration(k))
                .collect(),
        });
    }
    Ok(out)
}
