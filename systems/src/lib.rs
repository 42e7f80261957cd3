//! deepcloth-systems: the bevy_ecs runtime around the `deepcloth` core, and the `deepcloth`
//! command-line tool (`src/main.rs`, subcommands in `src/cli/`).
//!
//! A character is a body entity ([`BodyShape`], [`PoseSource`]); the plugin's stages, chained
//! in [`DeepClothSystems`] order, pull and skin its pose and render its root-frame body maps.
//! Systems only gather components, call core functions and write back.

pub mod cli;
mod components;
mod normal_map_render;
mod plugin;
mod pose_update;

pub use bevy_app;
pub use bevy_ecs;
pub use components::{BodyMapsState, BodyShape, CurrentPose, PoseSource, PosedBodyState};
pub use plugin::{
    BodyModelResource, DeepClothPlugin, DeepClothSystems, FrameClock, RuntimeConfig,
    two_core_task_pools,
};
