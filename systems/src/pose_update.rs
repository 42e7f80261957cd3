//! Stage PoseUpdate: advance the clock, sample each character's pose source, skin its body.

use crate::resources::{FrameClock, RuntimeConfig};
use crate::{BodyShape, CurrentPose, Placement, PoseSource, PosedBodyState};
use bevy_ecs::prelude::*;

/// Moves the clock one fixed step (the first frame stays at time 0).
pub fn advance_clock(mut clock: ResMut<FrameClock>, config: Res<RuntimeConfig>) {
    if clock.frame > 0 || clock.time > 0.0 {
        clock.time += config.frame_seconds();
    }
    clock.frame += 1;
}

/// Samples poses and skins bodies, in parallel across characters. A character whose pose is
/// unusable keeps its last good pose and body and is flagged; the others are not affected.
pub fn update_poses(
    clock: Res<FrameClock>,
    config: Res<RuntimeConfig>,
    mut q: Query<(
        &BodyShape,
        &mut PoseSource,
        &mut CurrentPose,
        &mut PosedBodyState,
        Option<&Placement>,
    )>,
) {
    let t = clock.time;
    let method = config.skinning;
    q.par_iter_mut()
        .for_each(|(shape, mut source, mut current, mut posed, placement)| {
            let (pose, state) = match &mut *source {
                PoseSource::Clip {
                    clip,
                    offset,
                    looping,
                } => clip.play(t + *offset, *looping),
                PoseSource::Stream(rx) => rx.sample(t),
            };
            let placed = match placement {
                Some(p) if pose.root_translation.is_finite() => {
                    let mut placed = pose.clone();
                    placed.root_translation += p.0;
                    std::borrow::Cow::Owned(placed)
                }
                _ => std::borrow::Cow::Borrowed(&pose),
            };
            // Reuse last frame's buffers when there are some.
            let result = match &mut posed.0 {
                Some(body) => shape.0.pose_into(&placed, method, body),
                None => shape.0.pose(&placed, method).map(|b| posed.0 = Some(b)),
            };
            match result {
                Ok(()) => {
                    current.pose = pose;
                    current.state = state;
                    current.fault = None;
                }
                Err(e) => {
                    current.state = state;
                    current.fault = Some(e);
                }
            }
        });
}
