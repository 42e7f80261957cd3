//! The training-data generator and its on-disk format (`docs/DATASET.md`): garments × body
//! shapes × motions, simulated, stored per frame as the body shape and pose plus each garment
//! vertex's offset from its body sub-vertex (root frame, f16).

pub mod anim_layout;
pub mod anim_samples;
mod baseline;
mod format;
mod generate;
mod jobs;
pub mod point_samples;
pub mod sampling;
pub mod scans;
mod split;
pub mod style_maps;

pub use baseline::SkinnedBaseline;
pub use format::{
    DatasetManifest, FORMAT_VERSION, GarmentRecord, Sequence, SequenceRecord, read_garment,
    read_sequence,
};
pub use generate::{
    DatasetRecipe, GenerateStats, MotionSource, PENDING, clip_windows, generate, generate_until,
    random_pose_clip,
};
pub use split::Split;
