//! PNG output, written atomically.

use crate::{Error, Result};
use std::path::Path;

/// Writes an RGB8 image (`width * height * 3` bytes, rows top to bottom) as PNG.
pub fn write_png_rgb(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    if rgb.len() != (width as usize) * (height as usize) * 3 {
        return Err(Error::InvalidArgument(format!(
            "image buffer of {} bytes does not match {width}x{height} RGB",
            rgb.len()
        )));
    }
    let mut bytes = Vec::new();
    image::write_buffer_with_format(
        &mut std::io::Cursor::new(&mut bytes),
        rgb,
        width,
        height,
        image::ExtendedColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::io(path, std::io::Error::other(e)))?;
    crate::io::write_atomic(path, &bytes)
}
