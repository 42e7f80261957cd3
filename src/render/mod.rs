//! A small CPU rasterizer for headless previews (contact sheets): orthographic views with a
//! depth buffer and Lambert shading, plus dots for joints.

mod canvas;

pub use canvas::{Canvas, OrthoView, SHEET_BACKGROUND};
