//! Images to PNG files: rendered frames, plots, curvature maps and previews.

use std::path::Path;

use super::files::write_atomically;

/// Encodes `rgba` (8-bit RGBA, rows top to bottom) as PNG.
pub fn encode_png(width: u32, height: u32, rgba: &[u8]) -> Result<Vec<u8>, png::EncodingError> {
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, width, height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(rgba)?;
    }
    Ok(bytes)
}

/// Writes `rgba` to `path` as PNG, atomically.
pub fn save_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> std::io::Result<()> {
    let bytes = encode_png(width, height, rgba).map_err(std::io::Error::other)?;
    write_atomically(path, &bytes)
}
