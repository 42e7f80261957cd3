//! The plugin: resources, and the stages as chained system sets.

use crate::collision_resolve::{build_body_colliders, resolve_collisions, resolve_garment_layers};
use crate::deform::{ActiveDeformer, deform_garments};
use crate::mesh_rebuild::{rebuild_meshes, update_visible_skin};
use crate::normal_map_render::render_body_maps;
use crate::pose_update::{advance_clock, update_poses};
use crate::stage_timing::{StageTimings, mark_frame_start, mark_stage_end};
use crate::style_decode::decode_styles;
use bevy_app::{App, Plugin, TaskPoolOptions, TaskPoolPlugin, Update};
use bevy_ecs::prelude::*;
use deepcloth::body::{BodyModel, SkinningMethod};
use deepcloth::uv::{BodyUvRaster, MapResolution};
use std::sync::Arc;

/// The runtime's stages, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeepClothSystems {
    /// Decode changed garment styles (ParamNet), advance the clock, pull poses from clips and
    /// streams, resample, skin the body.
    PoseUpdate,
    /// Render each body's root-frame normal and position maps.
    NormalMapRender,
    /// Deform the garments (the frame-level deformer: skinned now, AnimNet later).
    AnimNetDecode,
    /// Push garment vertices out of their posed body.
    CollisionResolve,
    /// Turn the resolved vertices into the final meshes.
    MeshRebuild,
}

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
    pub mesh_rebuild: crate::garment_stages::MeshRebuildMode,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        RuntimeConfig {
            map_resolution: MapResolution::R128,
            skinning: SkinningMethod::Linear,
            frame_rate: 30.0,
            collision_epsilon: 0.003,
            layer_gap: deepcloth::sim::layering::DEFAULT_LAYER_GAP_M,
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

/// Adds the resources and the stages to the `Update` schedule.
pub struct DeepClothPlugin {
    /// The body model.
    pub model: BodyModel,
    /// Configuration.
    pub config: RuntimeConfig,
}

impl Plugin for DeepClothPlugin {
    fn build(&self, app: &mut App) {
        let raster = Arc::new(BodyUvRaster::new(&self.model, self.config.map_resolution));
        app.insert_resource(self.config)
            .init_resource::<FrameClock>()
            .insert_resource(BodyModelResource {
                model: self.model.clone(),
                raster,
                triangle_bones: Arc::new(self.model.triangle_bones(deepcloth::body::MeshId::Body)),
            })
            .configure_sets(
                Update,
                (
                    DeepClothSystems::PoseUpdate,
                    DeepClothSystems::NormalMapRender,
                    DeepClothSystems::AnimNetDecode,
                    DeepClothSystems::CollisionResolve,
                    DeepClothSystems::MeshRebuild,
                )
                    .chain(),
            )
            .add_systems(
                Update,
                (decode_styles, advance_clock, update_poses)
                    .chain()
                    .in_set(DeepClothSystems::PoseUpdate),
            )
            .add_systems(
                Update,
                render_body_maps.in_set(DeepClothSystems::NormalMapRender),
            )
            .init_resource::<ActiveDeformer>()
            .add_systems(
                Update,
                deform_garments.in_set(DeepClothSystems::AnimNetDecode),
            )
            .add_systems(
                Update,
                (
                    build_body_colliders,
                    resolve_collisions,
                    resolve_garment_layers,
                )
                    .chain()
                    .in_set(DeepClothSystems::CollisionResolve),
            )
            .add_systems(
                Update,
                (rebuild_meshes, update_visible_skin).in_set(DeepClothSystems::MeshRebuild),
            );
        // Stage timing: a marker before the first stage and after each one.
        use DeepClothSystems as S;
        app.init_resource::<StageTimings>().add_systems(
            Update,
            (
                mark_frame_start.before(S::PoseUpdate),
                mark_stage_end::<0>
                    .after(S::PoseUpdate)
                    .before(S::NormalMapRender),
                mark_stage_end::<1>
                    .after(S::NormalMapRender)
                    .before(S::AnimNetDecode),
                mark_stage_end::<2>
                    .after(S::AnimNetDecode)
                    .before(S::CollisionResolve),
                mark_stage_end::<3>
                    .after(S::CollisionResolve)
                    .before(S::MeshRebuild),
                mark_stage_end::<4>.after(S::MeshRebuild),
            ),
        );
    }
}

/// Task pools for a 2-core machine: bevy's default split leaves one compute thread there, so
/// nothing would run in parallel (see `../shared/notes/STACK.md`).
pub fn two_core_task_pools() -> TaskPoolPlugin {
    let mut options = TaskPoolOptions::default();
    options.compute.min_threads = 2;
    TaskPoolPlugin {
        task_pool_options: options,
    }
}
