//! Components of a character's body entity. Spawning [`BodyShape`] and a [`PoseSource`] is
//! enough: the rest are required components, filled in by the stages.

use bevy_ecs::prelude::Component;
use deepcloth::body::{PosedBody, ShapedBody};
use deepcloth::motion::RetargetedClip;
use deepcloth::motion::{PoseReceiver, StreamState};
use deepcloth::rig::Pose;
use deepcloth::sim::MeshCollider;
use deepcloth::uv::BodyMaps;
use std::sync::Arc;

/// The body's shape: its shaped rest mesh and skeleton (shared, immutable). A character is
/// `world.spawn((BodyShape(body), source))`.
#[derive(Component, Debug, Clone)]
#[require(CurrentPose, PosedBodyState, BodyMapsState, BodyCollider, BodyMesh)]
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
    /// The pose used this frame (the last good one when the input is faulty; no rotations
    /// before the first good one).
    pub pose: Pose,
    /// State of the source.
    pub state: StreamState,
    /// Why this character was skipped this frame, if it was (NaN input, for example).
    pub fault: Option<deepcloth::Error>,
}

impl Default for CurrentPose {
    fn default() -> Self {
        CurrentPose {
            pose: Pose::rest(0),
            state: StreamState::Waiting,
            fault: None,
        }
    }
}

/// Where a character stands: added to its pose's root translation before skinning (the
/// recorded [`CurrentPose`] stays the source's pose).
#[derive(Component, Debug, Clone, Copy, PartialEq, Default)]
pub struct Placement(pub glam::Vec3);

/// The skinned body of this frame (none before the first usable pose).
#[derive(Component, Debug, Clone, Default)]
pub struct PosedBodyState(pub Option<PosedBody>);

/// The root-frame body normal and position maps of this frame.
#[derive(Component, Debug, Clone, Default)]
pub struct BodyMapsState(pub BodyMaps);

/// The body's mesh for rendering and export: its triangles without the skin its garments hide
/// (their outfits' `delete_verts`), refreshed when garments come or go.
#[derive(Component, Debug, Clone, Default)]
pub struct BodyMesh {
    /// Visible body triangles (indices into the body mesh).
    pub visible_triangles: Arc<Vec<[u32; 3]>>,
    /// Body-mesh vertices hidden.
    pub hidden_vertices: usize,
}

/// The posed body as a collider, rebuilt every frame (none before the first posed frame).
#[derive(Component, Debug, Clone, Default)]
pub struct BodyCollider(pub Option<Arc<MeshCollider>>);
