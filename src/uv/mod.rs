//! The body's UV layout as image space: the main chart (torso, arms, legs) fitted into the unit
//! square, the triangle rasterizer over it, the body normal and position maps, its motion
//! maps and its local frames.

mod body_frames;
mod body_maps;
mod body_motion;
mod chart;
mod distance_transform;
mod raster;

pub use body_frames::rotate_by_frames;
pub(crate) use body_maps::planar;
pub use body_maps::{
    BodyMaps, BodyUvRaster, MapResolution, POSITION_CHANNELS, bilinear_footprint, normal_map_rgb,
    position_channels, sample_bilinear,
};
pub use body_motion::{
    BodyHistory, MOTION_CHANNELS, MOTION_LAG_FRAMES, MOTION_LAGS_S, VELOCITY_SCALE_MPS,
    motion_lags_in_seconds,
};
pub use chart::UvChart;
pub use distance_transform::{
    MaskEncoding, bi_distance_transform, decode_mask, distance_transform, squared_distance_to,
};
pub use raster::{
    RasterPlan, TexelSample, rasterize_triangles, rasterize_triangles_by,
    rasterize_triangles_with_overlaps_by, uv_to_texel,
};
