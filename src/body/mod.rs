//! The MakeHuman hm08 body: bundle, macro shape, rig and skinning.

mod bundle;
mod import;
mod macros;
mod model;
mod skinning;

pub use bundle::{
    BUNDLE_VERSION, BodyBundle, BoneDef, MacroPart, MacroVariable, MeshPart, ShapeTarget,
    SkinWeights, TARGET_STEP_M, place_skeleton,
};
pub use import::{
    ImportReport, KEPT_MESHES, MPFB_PREFIX, RIG_NAME, import_body, write_body_assets,
};
pub use macros::{MACRO_NAMES, MacroParams};
pub use model::{BodyModel, MeshId, PosedBody, ShapedBody};
pub use skinning::{
    BoneTransforms, SkinningMethod, blended_transform, skin_dual_quaternion, skin_linear,
    top_four_influences,
};
