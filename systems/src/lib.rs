//! deepcloth-systems: the bevy_ecs runtime around the `deepcloth` core, and the `deepcloth`
//! command-line tool (`src/main.rs`, subcommands in `src/cli/`).
//!
//! A character is a body entity ([`BodyShape`], [`PoseSource`], [`BodyCollider`]) with garment
//! entities ([`GarmentOf`], [`GarmentModel`]); the plugin's stages, chained in
//! [`DeepClothSystems`] order, pull and skin the pose, render the root-frame body maps, deform
//! the garments, resolve their collisions with the body and rebuild their meshes.
//! Systems only gather components, call core functions and write back.

pub mod cli;
mod components;
mod garment_stages;
mod normal_map_render;
mod plugin;
mod pose_update;

pub use bevy_app;
pub use bevy_ecs;
pub use components::{
    BodyMapsState, BodyShape, CharacterBundle, CurrentPose, PoseSource, PosedBodyState,
};
pub use garment_stages::{
    ActiveDeformer, BodyCollider, DeformInput, GarmentDeformer, GarmentMesh, GarmentModel,
    GarmentOf, GarmentVertices, SkinnedDeformer,
};
pub use plugin::{
    BodyModelResource, DeepClothPlugin, DeepClothSystems, FrameClock, RuntimeConfig,
    two_core_task_pools,
};
