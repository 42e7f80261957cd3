//! Garments: MakeHuman outfits bound to the body, their correspondence to the body surface,
//! their UV-position maps, and the mesh rebuild from maps.

pub mod correspondence;
pub mod cylindrical;
mod kind;
pub mod library;
pub mod map_io;
pub mod map_tensor;
pub mod mhclo;
pub mod outfit;
pub mod procedural;
pub mod push_out;
pub mod rebuild;
pub mod regenerate;
pub mod rest_maps;
pub mod roundtrip;
pub mod style_space;
pub mod uv_map;

pub use correspondence::{
    BodySurface, Correspondence, CorrespondencePath, CorrespondenceStats, correspond,
};
pub use kind::{COLLAR_DEPTH_M, GarmentKind, WAISTBAND_DEPTH_M};
pub use map_tensor::MapTensor;
pub use mhclo::Mhclo;
pub use outfit::{Garment, Outfit};
pub use uv_map::{GarmentMapPlan, GarmentUvMap, PosedShiftMap};
