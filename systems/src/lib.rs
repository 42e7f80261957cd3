//! deepcloth-systems: the bevy_ecs runtime around the `deepcloth` core, and the `deepcloth`
//! command-line tool (`src/main.rs`, subcommands in `src/cli/`).
//!
//! A character is a body entity ([`BodyShape`], [`PoseSource`], [`BodyCollider`]) with garment
//! entities ([`GarmentOf`], [`GarmentModel`]); the plugin's stages, chained in
//! [`DeepClothSystems`] order, pull and skin the pose, render the root-frame body maps, deform
//! the garments, resolve their collisions with the body and rebuild their meshes.
//! Systems only gather components, call core functions and write back.

pub mod cli;
mod collision_resolve;
mod components;
pub mod crowd;
pub mod crowd_run;
mod deform;
mod garment_stages;
mod mesh_rebuild;
pub mod neural_deform;
mod normal_map_render;
mod plugin;
mod pose_update;
pub mod stage_timing;
mod style_decode;

pub use bevy_app;
pub use bevy_ecs;
pub use components::{
    BodyMapsState, BodyShape, CharacterBundle, CurrentPose, Placement, PoseSource, PosedBodyState,
};
pub use deform::{
    ActiveDeformer, DeformInput, DeformResult, GarmentDeformer, SimulatedDeformer, SkinnedDeformer,
};
pub use garment_stages::{
    BodyCollider, BodyMesh, GarmentBundle, GarmentFault, GarmentLayer, GarmentMesh, GarmentModel,
    GarmentOf, GarmentVertices, MeshRebuildMode,
};
pub use plugin::{
    BodyModelResource, DeepClothPlugin, DeepClothSystems, FrameClock, RuntimeConfig,
    two_core_task_pools,
};
pub use stage_timing::StageTimings;
pub use style_decode::{GarmentStyle, StyleModels, decode_styles};
