//! deepcloth-systems: the bevy_ecs runtime around the `deepcloth` core, and the `deepcloth`
//! command-line tool (`src/main.rs`, subcommands in `src/cli/`).
//!
//! A character is a body entity ([`BodyShape`] and a [`PoseSource`]; the rest are required
//! components) with garment entities ([`GarmentOf`], [`GarmentModel`]); the plugin's stages,
//! chained in
//! [`DeepClothSystems`] order, pull and skin the pose, render the root-frame body maps, deform
//! the garments, resolve their collisions with the body and rebuild their meshes.
//! Systems only gather components, call core functions and write back.

mod body_components;
pub mod cli;
mod collision_resolve;
pub mod crowd;
pub mod crowd_run;
mod deform;
mod faults;
mod garment_components;
mod mesh_rebuild;
pub mod neural_deform;
mod normal_map_render;
mod plugin;
mod pose_update;
mod resources;
pub mod stage_timing;
mod style_decode;

pub use bevy_app;
pub use bevy_ecs;
pub use body_components::{
    BodyCollider, BodyMapsState, BodyMesh, BodyShape, CurrentPose, Placement, PoseSource,
    PosedBodyState,
};
pub use deform::{
    ActiveDeformer, DeformInput, DeformResult, GarmentDeformer, SimulatedDeformer, SkinnedDeformer,
};
pub use faults::RuntimeFault;
pub use garment_components::{
    GarmentFault, GarmentLayer, GarmentMesh, GarmentModel, GarmentOf, GarmentVertices,
};
pub use plugin::{DeepClothPlugin, DeepClothSystems, headless_app, two_core_task_pools};
pub use resources::{BodyModelResource, FrameClock, MeshRebuildMode, RuntimeConfig};
pub use stage_timing::StageTimings;
pub use style_decode::{GarmentStyle, StyleDecodeStats, StyleModels, decode_styles};
