//! deepcloth: the core of DeepCloth (Su, Yu, Wang, Liu, TPAMI 2022) on the MakeHuman hm08 body.
//!
//! This crate has no ECS dependency. It holds the rig (skeleton, pose), the body model (shape, skinning), pose streams
//! (BVH, retargeting, sampling, channels), the body's UV-space maps and the IO around them. The
//! bevy runtime and the command-line tool live in the `deepcloth-systems` crate.

pub mod assets;
pub mod body;
pub mod dataset;
pub mod error;
pub mod garment;
pub mod geometry;
pub mod io;
pub mod mesh;
pub mod motion;
pub mod render;
pub mod rig;
pub mod sim;
pub mod uv;

pub use error::{Divergence, Error, Result};

/// Commonly used types.
pub mod prelude {
    pub use crate::body::{BodyModel, MacroParams, PosedBody, ShapedBody};
    pub use crate::error::{Divergence, Error, Result};
    pub use crate::motion::{Bvh, Retargeter};
    pub use crate::rig::Pose;
    pub use crate::uv::{BodyMaps, BodyUvRaster, MapResolution};
}
