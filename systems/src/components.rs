//! Components of a character's body entity.

use bevy_ecs::prelude::{Bundle, Component};
use deepcloth::body::{PosedBody, ShapedBody};
use deepcloth::motion::stream::{PoseReceiver, StreamState};
use deepcloth::motion::{Pose, RetargetedClip};
use deepcloth::uv::BodyMaps;
use std::sync::Arc;

/// The body's shape: its shaped rest mesh and skeleton (shared, immutable).
#[derive(Component, Debug, Clone)]
pub struct BodyShape(pub Arc<ShapedBody>);

/// Where a character's poses come from.
#[derive(Component, Debug)]
pub enum PoseSource {
    /// A retargeted clip, sampled at the frame clock's time plus `offset` seconds.
    Clip {
        /// The clip.
        clip: Arc<RetargetedClip>,
        /// Time offset, seconds.
        offset: f64,
        /// Whether the clip loops.
        looping: bool,
    },
    /// A live stream from a producer thread, sampled at the frame clock's time.
    Stream(PoseReceiver),
}

/// The pose of this frame, the stream's state, and a fault if the pose was unusable.
#[derive(Component, Debug, Clone)]
pub struct CurrentPose {
    /// The pose used this frame (the last good one when the input is faulty).
    pub pose: Pose,
    /// State of the source.
    pub state: StreamState,
    /// Why this character was skipped this frame, if it was (NaN input, for example).
    pub fault: Option<String>,
}

/// Where a character stands: added to its pose's root translation before skinning (the
/// recorded [`CurrentPose`] stays the source's pose).
#[derive(Component, Debug, Clone, Copy, PartialEq, Default)]
pub struct Placement(pub glam::Vec3);

/// The skinned body of this frame.
#[derive(Component, Debug, Clone, Default)]
pub struct PosedBodyState(pub PosedBody);

/// The root-frame body normal and position maps of this frame.
#[derive(Component, Debug, Clone, Default)]
pub struct BodyMapsState(pub BodyMaps);

/// Everything a character's body entity needs: `world.spawn(CharacterBundle::new(body, source))`.
#[derive(Bundle)]
pub struct CharacterBundle {
    /// Shape.
    pub shape: BodyShape,
    /// Pose source.
    pub source: PoseSource,
    /// This frame's pose (the rest pose until the first update).
    pub current: CurrentPose,
    /// Skinned body.
    pub posed: PosedBodyState,
    /// Body maps.
    pub maps: BodyMapsState,
    /// Collider for the garments' collision resolve.
    pub collider: crate::garment_stages::BodyCollider,
    /// Visible skin.
    pub mesh: crate::garment_stages::BodyMesh,
}

impl CharacterBundle {
    /// A character of `body` driven by `source`.
    pub fn new(body: Arc<ShapedBody>, source: PoseSource) -> Self {
        let n = body.skeleton.len();
        CharacterBundle {
            shape: BodyShape(body),
            source,
            current: CurrentPose {
                pose: Pose::rest(n),
                state: StreamState::Waiting,
                fault: None,
            },
            posed: PosedBodyState::default(),
            maps: BodyMapsState::default(),
            collider: Default::default(),
            mesh: Default::default(),
        }
    }
}
