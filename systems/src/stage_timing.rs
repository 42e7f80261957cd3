//! Wall-clock time of each stage: a marker system runs between every two chained stages (and
//! before the first and after the last) and charges the time since the previous marker to the
//! stage that just ended.

use crate::plugin::DeepClothSystems;
use bevy_ecs::prelude::*;
use std::time::Instant;

/// The stages in order, as they are timed.
pub const STAGES: [DeepClothSystems; 5] = [
    DeepClothSystems::PoseUpdate,
    DeepClothSystems::NormalMapRender,
    DeepClothSystems::AnimNetDecode,
    DeepClothSystems::CollisionResolve,
    DeepClothSystems::MeshRebuild,
];

/// Accumulated stage times since the last [`StageTimings::reset`].
#[derive(Resource, Debug, Clone, Default)]
pub struct StageTimings {
    /// Seconds spent in each stage of [`STAGES`].
    pub seconds: [f64; 5],
    /// Frames timed.
    pub frames: u64,
    last: Option<Instant>,
}

impl StageTimings {
    /// Mean milliseconds a frame of each stage.
    pub fn mean_ms(&self) -> [f64; 5] {
        let f = self.frames.max(1) as f64;
        self.seconds.map(|s| s * 1e3 / f)
    }

    /// Forgets the times so far (to leave warm-up frames out).
    pub fn reset(&mut self) {
        *self = StageTimings::default();
    }
}

/// Marker before the first stage.
pub fn mark_frame_start(mut t: ResMut<StageTimings>) {
    t.last = Some(Instant::now());
}

/// Marker after stage `K` (the index in [`STAGES`]).
pub fn mark_stage_end<const K: usize>(mut t: ResMut<StageTimings>) {
    let now = Instant::now();
    if let Some(last) = t.last {
        t.seconds[K] += (now - last).as_secs_f64();
    }
    t.last = Some(now);
    if K == STAGES.len() - 1 {
        t.frames += 1;
    }
}
