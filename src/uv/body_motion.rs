//! The body's motion as maps, for a network that should see dynamics (cloth lags behind a
//! moving body and swings after it stops): per texel, the body surface's mean velocity over
//! each of a few lags ([`MOTION_LAGS_S`] unless a network asks for others), in the current root
//! frame (so walking forward shows as wind from the front). Two lags give velocity and, by their
//! difference, acceleration; a longer one tells how the body moved while the cloth swung.
//!
//! Training reads earlier stored frames; the runtime keeps a short [`BodyHistory`]. Both clamp
//! at the start of the motion to the oldest frame they have while dividing by the full lag, so
//! a body that has just appeared reads as slower than it is, in the same way in both.

use crate::uv::BodyUvRaster;
use glam::{Quat, Vec3};
use std::collections::VecDeque;

/// How far back the earlier body positions are taken by default, frames at 30 fps.
pub const MOTION_LAG_FRAMES: [usize; 2] = [1, 4];
/// [`MOTION_LAG_FRAMES`] in seconds.
pub const MOTION_LAGS_S: [f32; 2] = [
    MOTION_LAG_FRAMES[0] as f32 / 30.0,
    MOTION_LAG_FRAMES[1] as f32 / 30.0,
];

/// Lags given as frames at 30 fps (how networks record them), in seconds.
pub fn motion_lags_in_seconds(frames: &[usize]) -> Vec<f32> {
    frames.iter().map(|&f| f as f32 / 30.0).collect()
}
/// Metres a second a unit of a velocity channel.
pub const VELOCITY_SCALE_MPS: f32 = 2.0;
/// Channels of the default motion maps: a root-frame velocity a lag.
pub const MOTION_CHANNELS: usize = 3 * MOTION_LAGS_S.len();

impl BodyUvRaster {
    /// Planar `[3 * lags_s.len(), R, R]` motion maps: for each lag `i`, the root-frame
    /// velocity `(now - earlier[i]) / lags_s[i]` of the body surface per texel, in
    /// [`VELOCITY_SCALE_MPS`] units. `now` and `earlier` (one a lag) are world positions of the
    /// body mesh's vertices; `heading` is the current root frame's. Empty texels hold zero.
    pub fn render_motion(
        &self,
        now: &[Vec3],
        earlier: &[&[Vec3]],
        lags_s: &[f32],
        heading: Quat,
    ) -> Vec<f32> {
        let n = self.plan.res * self.plan.res;
        let mut out = vec![0.0; 3 * n * earlier.len()];
        let inv = heading.inverse();
        for (i, before) in earlier.iter().enumerate() {
            let lag = lags_s.get(i).copied().unwrap_or(MOTION_LAGS_S[0]);
            let k = 1.0 / (lag * VELOCITY_SCALE_MPS);
            let base = 3 * n * i;
            for s in &self.plan.samples {
                let [a, b, c] = self.corners[s.triangle as usize].map(|v| v as usize);
                let w = s.bary;
                let d = (now[a] - before[a]) * w.x
                    + (now[b] - before[b]) * w.y
                    + (now[c] - before[c]) * w.z;
                let v = inv * d * k;
                let t = s.texel as usize;
                out[base + t] = v.x;
                out[base + n + t] = v.y;
                out[base + 2 * n + t] = v.z;
            }
        }
        out
    }
}

/// A body's recent surface positions (world frame, body mesh vertices) with their times, as the
/// runtime sees them frame by frame.
#[derive(Debug, Clone)]
pub struct BodyHistory {
    frames: VecDeque<(f64, Vec<Vec3>)>,
    /// Seconds of history kept: the longest lag read.
    horizon_s: f64,
}

impl Default for BodyHistory {
    /// A history for the default lags.
    fn default() -> Self {
        Self::new(MOTION_LAGS_S[MOTION_LAGS_S.len() - 1])
    }
}

impl BodyHistory {
    /// An empty history that keeps `longest_lag_s` seconds.
    pub fn new(longest_lag_s: f32) -> Self {
        BodyHistory {
            frames: VecDeque::new(),
            horizon_s: longest_lag_s.max(0.0) as f64,
        }
    }

    /// Records the body at time `t` (seconds, increasing). Frames older than the longest lag
    /// are dropped, keeping one beyond it to interpolate from.
    pub fn push(&mut self, t: f64, positions: &[Vec3]) {
        if self.frames.back().is_some_and(|(last, _)| t <= *last) {
            // Time went back (a clip restarted): the history no longer applies.
            self.frames.clear();
        }
        self.frames.push_back((t, positions.to_vec()));
        let horizon = t - self.horizon_s;
        while self.frames.len() > 2 && self.frames[1].0 <= horizon {
            self.frames.pop_front();
        }
    }

    /// Frames held.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The body at time `t`: interpolated between the frames around it, the oldest frame before
    /// the history starts, the newest after it. `None` when empty.
    pub fn at(&self, t: f64) -> Option<Vec<Vec3>> {
        let (first, last) = (self.frames.front()?, self.frames.back()?);
        if t <= first.0 {
            return Some(first.1.clone());
        }
        if t >= last.0 {
            return Some(last.1.clone());
        }
        let j = self.frames.iter().position(|(ft, _)| *ft >= t)?;
        let (t0, a) = &self.frames[j - 1];
        let (t1, b) = &self.frames[j];
        let w = ((t - t0) / (t1 - t0)) as f32;
        Some(a.iter().zip(b).map(|(p, q)| p.lerp(*q, w)).collect())
    }

    /// The motion maps of the newest frame at `lags_s` (see
    /// [`BodyUvRaster::render_motion`]; lags past the history's horizon read its oldest frame),
    /// zero when the history is empty.
    pub fn motion(&self, raster: &BodyUvRaster, heading: Quat, lags_s: &[f32]) -> Vec<f32> {
        let n = raster.plan.res * raster.plan.res;
        let Some((now_t, now)) = self.frames.back() else {
            return vec![0.0; 3 * lags_s.len() * n];
        };
        let earlier: Vec<Vec<Vec3>> = lags_s
            .iter()
            .map(|&lag| self.at(now_t - lag as f64).expect("not empty"))
            .collect();
        let refs: Vec<&[Vec3]> = earlier.iter().map(Vec::as_slice).collect();
        raster.render_motion(now, &refs, lags_s, heading)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_interpolates_clamps_and_forgets() {
        let mut h = BodyHistory::default();
        assert!(h.at(0.0).is_none());
        for f in 0..10 {
            h.push(f as f64 * 0.1, &[Vec3::splat(f as f32)]);
        }
        // 0.9 s now: 0.9 - 4/30 needs the frame at 0.7 and the one before it.
        assert!(h.len() <= 4, "{} frames kept", h.len());
        let p = h.at(0.85).unwrap()[0];
        assert!((p.x - 8.5).abs() < 1e-5, "{p}");
        assert_eq!(h.at(5.0).unwrap()[0], Vec3::splat(9.0));
        h.push(0.0, &[Vec3::ONE]);
        assert_eq!(h.len(), 1, "time going back restarts the history");
        assert_eq!(
            h.at(-1.0).unwrap()[0],
            Vec3::ONE,
            "clamped to the oldest frame"
        );
    }

    #[test]
    fn a_longer_lag_keeps_a_longer_history() {
        let mut short = BodyHistory::default();
        let mut long = BodyHistory::new(12.0 / 30.0);
        for f in 0..30 {
            let t = f as f64 / 30.0;
            short.push(t, &[Vec3::splat(f as f32)]);
            long.push(t, &[Vec3::splat(f as f32)]);
        }
        // Now 29/30 s: the long history still holds frame 17 exactly.
        assert!((long.at(17.0 / 30.0).unwrap()[0].x - 17.0).abs() < 1e-4);
        assert!(
            short.len() <= 6 && long.len() >= 13,
            "{} {}",
            short.len(),
            long.len()
        );
    }
}
