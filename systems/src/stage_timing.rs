//! Wall-clock time of each stage: a marker system runs between every two chained stages (and
//! before the first and after the last) and charges the time since the previous marker to the
//! stage that just ended. The markers are made from [`DeepClothSystems::ALL`].

use crate::plugin::DeepClothSystems;
use bevy_app::App;
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::InternedScheduleLabel;
use std::time::Instant;

/// Stages timed, as many as [`DeepClothSystems::ALL`] lists.
pub const STAGE_COUNT: usize = DeepClothSystems::ALL.len();

/// Accumulated stage times since the last [`StageTimings::reset`].
#[derive(Resource, Debug, Clone, Default)]
pub struct StageTimings {
    /// Seconds spent in each stage of [`DeepClothSystems::ALL`].
    pub seconds: [f64; STAGE_COUNT],
    /// Frames timed.
    pub frames: u64,
    last: Option<Instant>,
}

impl StageTimings {
    /// Mean milliseconds a frame of each stage.
    pub fn mean_ms(&self) -> [f64; STAGE_COUNT] {
        let f = self.frames.max(1) as f64;
        self.seconds.map(|s| s * 1e3 / f)
    }

    /// Forgets the times so far (to leave warm-up frames out).
    pub fn reset(&mut self) {
        *self = StageTimings::default();
    }

    /// Charges the time since the last marker to stage `k`.
    fn end_stage(&mut self, k: usize) {
        let now = Instant::now();
        if let Some(last) = self.last {
            self.seconds[k] += (now - last).as_secs_f64();
        }
        self.last = Some(now);
        if k == STAGE_COUNT - 1 {
            self.frames += 1;
        }
    }
}

/// Adds a marker before the first stage and one after each stage (before the next) to
/// `schedule`.
pub(crate) fn add_stage_timing(app: &mut App, schedule: InternedScheduleLabel) {
    let stages = DeepClothSystems::ALL;
    app.add_systems(
        schedule,
        (|mut t: ResMut<StageTimings>| t.last = Some(Instant::now())).before(stages[0]),
    );
    for (k, stage) in stages.into_iter().enumerate() {
        let marker = (move |mut t: ResMut<StageTimings>| t.end_stage(k)).after(stage);
        match stages.get(k + 1) {
            Some(next) => app.add_systems(schedule, marker.before(*next)),
            None => app.add_systems(schedule, marker),
        };
    }
}
