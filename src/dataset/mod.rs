//! The training-data generator and its on-disk format (`docs/DATASET.md`): garments × body
//! shapes × motions, simulated, stored per frame as the body shape and pose plus each garment
//! vertex's offset from its body sub-vertex (root frame, f16).

mod anim_layout;
mod anim_samples;
mod baseline;
mod error_split;
mod format;
mod generate;
mod jobs;
mod point_samples;
mod sampling;
mod scan_projection;
mod scans;
mod split;
pub mod style_maps;

pub use anim_layout::{AnimLayout, GarmentMaps, SHIFT_SCALE_M};
pub use anim_samples::{
    AnimDataset, AnimGarment, AnimInput, AnimSample, FrameInputs, RenderedFrame, SetAside,
    frame_inputs, masked_residual, predicted_offsets,
};
pub use baseline::SkinnedBaseline;
pub use error_split::static_and_dynamic;
pub use format::{
    DatasetManifest, FORMAT_VERSION, GarmentRecord, Sequence, SequenceRecord, read_garment,
    read_sequence,
};
pub use generate::{
    DatasetRecipe, GenerateLimits, GenerateStats, MotionSource, PENDING, clip_windows, generate,
    generate_within, held_lead_in, random_pose_clip, with_lead_in,
};
pub use point_samples::{
    BODY_POINT_FEATURES, BODY_POINTS, GARMENT_POINT_FEATURES, PointSample, body_point_vertices,
    point_features, point_offsets,
};
pub use sampling::{ClipSource, PlannedSequence, Sampling, spread_shapes};
pub use scan_projection::{project_scan, project_scan_tensor, project_skirt_scan};
pub use scans::{
    BodyAnchor, ScanSample, ScanSpec, add_noise, body_anchors, cut_holes, median_body_distance,
    sample_surface, scan_sample, synthetic_scan,
};
pub use split::Split;
