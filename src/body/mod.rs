//! The MakeHuman hm08 body: bundle, macro shape, rig and skinning.

pub mod bundle;
pub mod import;
pub mod macros;
mod model;
pub mod skinning;

pub use bundle::BodyBundle;
pub use macros::MacroParams;
pub use model::{BodyModel, MeshId, PosedBody, ShapedBody};
pub use skinning::{BoneTransforms, SkinningMethod};
