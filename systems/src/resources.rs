//! The runtime's resources: its configuration, its clock and the shared body model.

use bevy_ecs::prelude::*;
use deepcloth::body::{BodyModel, SkinningMethod};
use deepcloth::uv::{BodyUvRaster, MapResolution};
use std::sync::Arc;

/// Runtime configuration.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct RuntimeConfig {
    /// Resolution of the body maps. Default: `MapResolution::R128`.
    pub map_resolution: MapResolution,
    /// Skinning method. Default: `SkinningMethod::Linear`.
    pub skinning: SkinningMethod,
    /// Frames per second of the runtime's clock. Default: `30.0`.
    pub frame_rate: f64,
    /// Clearance collision resolve keeps above the skin, metres. Default: `0.003`.
    pub collision_epsilon: f32,
    /// Gap the layer resolve keeps between an outfit's garments, metres. Default: `0.003`.
    pub layer_gap: f32,
    /// What the mesh rebuild produces. Default: `MeshRebuildMode::Artist`.
    pub mesh_rebuild: MeshRebuildMode,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        RuntimeConfig {
            map_resolution: MapResolution::R128,
            skinning: SkinningMethod::Linear,
            frame_rate: 30.0,
            collision_epsilon: 0.003,
            layer_gap: deepcloth::sim::DEFAULT_LAYER_GAP_M,
            mesh_rebuild: Default::default(),
        }
    }
}

/// The runtime's clock: a fixed step a frame, so runs are reproducible.
#[derive(Resource, Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameClock {
    /// Frames stepped so far.
    pub frame: u64,
    /// Time of the current frame, seconds.
    pub time: f64,
}

/// The body model shared by every character, and its UV raster plan.
#[derive(Resource, Debug, Clone)]
pub struct BodyModelResource {
    /// The model.
    pub model: BodyModel,
    /// The raster plan at the configured resolution.
    pub raster: Arc<BodyUvRaster>,
    /// The bone carrying each body triangle (the body colliders' trees group by it, so that
    /// refitting them to each frame's pose keeps their boxes tight).
    pub triangle_bones: Arc<Vec<u32>>,
}

impl RuntimeConfig {
    /// Seconds a frame of the runtime's clock: the one place the frame length comes from.
    pub fn frame_seconds(&self) -> f64 {
        1.0 / self.frame_rate
    }
}

impl BodyModelResource {
    /// The model with its raster plan at `res`.
    pub fn new(model: &BodyModel, res: MapResolution) -> Self {
        BodyModelResource {
            model: model.clone(),
            raster: Arc::new(BodyUvRaster::new(model, res)),
            triangle_bones: Arc::new(model.triangle_bones(deepcloth::body::MeshId::Body)),
        }
    }
}

/// What the mesh rebuild stage produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MeshRebuildMode {
    /// The artist topology over the resolved vertices, with vertex normals.
    #[default]
    Artist,
    /// Also a mesh regenerated from the posed shift map and the mask alone (what an edited or
    /// interpolated garment, which has no artist mesh, is drawn with).
    Regenerated,
}
