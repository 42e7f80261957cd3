//! Pose streams: a producer thread per source sends timestamped poses over a crossbeam channel;
//! the consumer resamples them at its own frame rate (slerp), holds the last pose when the
//! stream stalls or closes, and reports which. Bad poses are refused when sent.

use crate::motion::RetargetedClip;
use crate::rig::Pose;
use crate::{Error, Result};
use crossbeam::channel::{Receiver, Sender, TryRecvError, bounded};
use std::collections::VecDeque;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A pose with its time on the stream's clock, seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedPose {
    /// Seconds.
    pub time: f64,
    /// The pose.
    pub pose: Pose,
}

/// What a stream is doing, as seen by its consumer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StreamState {
    /// Nothing received yet: the rest pose is returned.
    Waiting,
    /// Samples bracket the requested time (or are only just behind it).
    Live,
    /// The newest sample is older than the stall tolerance: its pose is held.
    Stalled,
    /// The producer has gone and every sample is in the past: the last pose is held.
    Closed,
}

/// The producing end; validates every pose before it enters the channel.
#[derive(Debug, Clone)]
pub struct PoseSender {
    tx: Sender<TimedPose>,
    bones: usize,
    last_time: f64,
}

/// The consuming end, with its resampling buffer.
#[derive(Debug)]
pub struct PoseReceiver {
    rx: Receiver<TimedPose>,
    bones: usize,
    buffer: VecDeque<TimedPose>,
    disconnected: bool,
    /// How far behind the requested time the newest sample may be before the stream counts as
    /// stalled, seconds. Default: `0.25`.
    pub stall_after: f64,
}

/// A bounded channel for poses of a rig with `bones` bones.
pub fn pose_channel(bones: usize, capacity: usize) -> (PoseSender, PoseReceiver) {
    let (tx, rx) = bounded(capacity.max(1));
    (
        PoseSender {
            tx,
            bones,
            last_time: f64::NEG_INFINITY,
        },
        PoseReceiver {
            rx,
            bones,
            buffer: VecDeque::new(),
            disconnected: false,
            stall_after: 0.25,
        },
    )
}

impl PoseSender {
    /// Sends a pose stamped `time`. Refuses NaN, non-unit rotations, out-of-range roots, a wrong
    /// bone count and time going backwards; fails once the receiver is gone.
    pub fn send(&mut self, time: f64, pose: Pose) -> Result<()> {
        pose.validate(self.bones)?;
        if !time.is_finite() || time < self.last_time {
            return Err(Error::InvalidPose {
                frame: None,
                message: format!(
                    "timestamp {time} is not finite or goes back from {}",
                    self.last_time
                ),
            });
        }
        self.last_time = time;
        self.tx
            .send(TimedPose { time, pose })
            .map_err(|_| Error::InvalidArgument("pose stream receiver has been dropped".into()))
    }
}

impl PoseReceiver {
    /// The pose at time `t` on the stream's clock, and the stream's state.
    pub fn sample(&mut self, t: f64) -> (Pose, StreamState) {
        loop {
            match self.rx.try_recv() {
                Ok(p) => self.buffer.push_back(p),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.disconnected = true;
                    break;
                }
            }
        }
        // Keep one sample at or before t, and everything after it.
        while self.buffer.len() >= 2 && self.buffer[1].time <= t {
            self.buffer.pop_front();
        }
        let Some(first) = self.buffer.front() else {
            let state = if self.disconnected {
                StreamState::Closed
            } else {
                StreamState::Waiting
            };
            return (Pose::rest(self.bones), state);
        };
        if t <= first.time {
            return (first.pose.clone(), StreamState::Live);
        }
        if let Some(next) = self.buffer.get(1) {
            let w = ((t - first.time) / (next.time - first.time).max(1e-12)) as f32;
            return (
                first.pose.interpolate(&next.pose, w.clamp(0.0, 1.0)),
                StreamState::Live,
            );
        }
        let state = if self.disconnected {
            StreamState::Closed
        } else if t - first.time > self.stall_after {
            StreamState::Stalled
        } else {
            StreamState::Live
        };
        (first.pose.clone(), state)
    }
}

/// How a producer paces its samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// As fast as the channel accepts them (tests, offline work).
    Unpaced,
    /// At the clip's own rate times `speed`, on the wall clock.
    RealTime {
        /// Playback speed.
        speed: f64,
    },
}

/// Starts a thread that streams `clip` frame by frame (looping `loops` times, time stamps
/// continuing) and returns when done or when the receiver is dropped.
pub fn spawn_clip_producer(
    clip: Arc<RetargetedClip>,
    mut sender: PoseSender,
    pacing: Pacing,
    loops: usize,
) -> JoinHandle<Result<()>> {
    std::thread::spawn(move || {
        let start = Instant::now();
        let dt = clip.frame_time as f64;
        let n = clip.poses.len();
        for k in 0..n * loops.max(1) {
            let time = k as f64 * dt;
            if let Pacing::RealTime { speed } = pacing {
                let due = Duration::from_secs_f64(time / speed.max(1e-6));
                if let Some(wait) = due.checked_sub(start.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            if sender.send(time, clip.poses[k % n].clone()).is_err() {
                break;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    fn pose_at(angle: f32) -> Pose {
        let mut p = Pose::rest(2);
        p.rotations[1] = Quat::from_rotation_z(angle);
        p.root_translation = Vec3::X * angle;
        p
    }

    #[test]
    fn resamples_between_samples() {
        let (mut tx, mut rx) = pose_channel(2, 16);
        tx.send(0.0, pose_at(0.0)).unwrap();
        tx.send(0.1, pose_at(1.0)).unwrap();
        let (p, s) = rx.sample(0.025);
        assert_eq!(s, StreamState::Live);
        assert!(p.rotations[1].angle_between(Quat::from_rotation_z(0.25)) < 1e-5);
        assert!((p.root_translation.x - 0.25).abs() < 1e-6);
    }

    #[test]
    fn stall_holds_the_last_pose_and_close_is_reported() {
        let (mut tx, mut rx) = pose_channel(2, 16);
        assert_eq!(rx.sample(0.0).1, StreamState::Waiting);
        tx.send(0.0, pose_at(0.5)).unwrap();
        assert_eq!(rx.sample(0.1).1, StreamState::Live);
        let (p, s) = rx.sample(1.0);
        assert_eq!(s, StreamState::Stalled);
        assert_eq!(p, pose_at(0.5));
        drop(tx);
        let (p, s) = rx.sample(2.0);
        assert_eq!(s, StreamState::Closed);
        assert_eq!(p, pose_at(0.5));
    }

    #[test]
    fn bad_poses_are_refused_at_the_boundary() {
        let (mut tx, mut rx) = pose_channel(2, 16);
        let mut nan = pose_at(0.1);
        nan.rotations[0].x = f32::NAN;
        assert!(matches!(tx.send(0.0, nan), Err(Error::InvalidPose { .. })));
        assert!(tx.send(0.0, Pose::rest(3)).is_err());
        tx.send(1.0, pose_at(0.1)).unwrap();
        assert!(tx.send(0.5, pose_at(0.1)).is_err(), "time going backwards");
        assert_eq!(rx.sample(1.0).0, pose_at(0.1));
    }

    #[test]
    fn producer_thread_streams_a_clip() {
        let clip = Arc::new(RetargetedClip {
            poses: (0..10).map(|i| pose_at(i as f32 * 0.1)).collect(),
            frame_time: 0.01,
        });
        let (tx, mut rx) = pose_channel(2, 64);
        let h = spawn_clip_producer(clip, tx, Pacing::Unpaced, 1);
        h.join().unwrap().unwrap();
        // Resampled at 300 Hz from 100 Hz: values follow t * 10 within float error.
        for k in 0..27 {
            let t = k as f64 / 300.0;
            let (p, s) = rx.sample(t);
            assert_eq!(s, StreamState::Live);
            assert!(
                (p.root_translation.x - (t as f32) * 10.0).abs() < 1e-4,
                "t {t}"
            );
        }
        assert_eq!(rx.sample(0.2).1, StreamState::Closed);
    }
}
