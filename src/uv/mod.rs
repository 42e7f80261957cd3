//! The body's UV layout as image space: the main chart (torso, arms, legs) fitted into the unit
//! square, the triangle rasterizer over it, and the body normal and position maps.

mod body_maps;
mod chart;
mod raster;

pub use body_maps::{BodyMaps, BodyUvRaster, MapResolution, normal_map_rgb, sample_bilinear};
pub use chart::UvChart;
pub use raster::{RasterPlan, TexelSample, rasterize_triangles};
