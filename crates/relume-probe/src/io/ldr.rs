//! 8- and 16-bit PNG, JPEG and TIFF through `image`, sRGB-decoded to linear; float TIFF as
//! the linear values it holds.

use std::io::Cursor;

use crate::color::{linear_to_srgb, srgb_to_linear};
use crate::error::{Error, ErrorKind, Result};
use crate::image::HdrImage;

/// A decoded LDR image and how many of its pixels had a channel at the format's maximum.
pub struct Ldr {
    /// Linear RGB, turned upright as the file's EXIF orientation says.
    pub image: HdrImage,
    /// Pixels with at least one channel at full scale: their true radiance is unknown.
    pub clipped: usize,
    /// The EXIF orientation applied, when it was not the identity.
    pub orientation: Option<image::metadata::Orientation>,
    /// Whether the samples were floats, read as linear values (a float TIFF).
    pub linear: bool,
}

/// Decodes PNG or JPEG bytes, refusing sizes above `max_pixels` before decoding.
pub fn decode(bytes: &[u8], what: &str, max_pixels: u64) -> Result<Ldr> {
    let reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::invalid(what, e.to_string()))?;
    let (w, h) = reader.into_dimensions().map_err(|e| image_error(what, "unreadable image", e))?;
    if (w as u64) * (h as u64) > max_pixels {
        return Err(Error::too_large(what, w as u64, h as u64, max_pixels));
    }
    let reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::invalid(what, e.to_string()))?;
    if reader.format() == Some(image::ImageFormat::Jpeg) && jpeg_is_cut_short(bytes) {
        // The decoder would fill the missing rows with grey and say nothing.
        return Err(Error::new(what, ErrorKind::Truncated, JPEG_CUT_SHORT));
    }
    let corrupt = |e: image::ImageError| image_error(what, "corrupt image", e);
    let mut decoder = reader.into_decoder().map_err(corrupt)?;
    // Cameras store a rotated photo as it was shot, with EXIF saying how to turn it upright.
    let orientation =
        image::ImageDecoder::orientation(&mut decoder).unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut decoded = image::DynamicImage::from_decoder(decoder).map_err(corrupt)?;
    decoded.apply_orientation(orientation);
    let orientation = (orientation != image::metadata::Orientation::NoTransforms).then_some(orientation);
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    if matches!(decoded.color(), image::ColorType::Rgb32F | image::ColorType::Rgba32F) {
        // Floats are light as stored: no transfer curve to undo, and no maximum to clip at.
        let pixels: Vec<[f32; 3]> = decoded.into_rgb32f().pixels().map(|p| p.0).collect();
        return Ok(Ldr { image: HdrImage::new(w, h, pixels)?, clipped: 0, orientation, linear: true });
    }
    let sixteen = matches!(decoded.color().bytes_per_pixel() / decoded.color().channel_count().max(1), 2..);
    let mut clipped = 0;
    let pixels: Vec<[f32; 3]> = if sixteen {
        let rgb = decoded.into_rgb16();
        rgb.pixels()
            .map(|p| {
                clipped += usize::from(p.0.contains(&u16::MAX));
                p.0.map(|c| srgb_to_linear(c as f32 / 65535.0))
            })
            .collect()
    } else {
        let lut: Vec<f32> = (0..256).map(|i| srgb_to_linear(i as f32 / 255.0)).collect();
        let rgb = decoded.into_rgb8();
        rgb.pixels()
            .map(|p| {
                clipped += usize::from(p.0.contains(&u8::MAX));
                p.0.map(|c| lut[c as usize])
            })
            .collect()
    };
    Ok(Ldr { image: HdrImage::new(w, h, pixels)?, clipped, orientation, linear: false })
}

/// An `image` error as relume's: a file that ends early (the decoders report it as an I/O
/// error) is [`ErrorKind::Truncated`]; the rest are invalid, said with what was being done.
fn image_error(what: &str, doing: &str, e: image::ImageError) -> Error {
    match &e {
        image::ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::new(what, ErrorKind::Truncated, format!("truncated image ({e})"))
        }
        _ => Error::invalid(what, format!("{doing}: {e}")),
    }
}

/// What a JPEG cut short is refused with.
pub const JPEG_CUT_SHORT: &str = "the JPEG ends early: no end-of-image marker after its last scan";

/// Whether a JPEG's bytes lack an end-of-image marker after their last start-of-scan: the file
/// was cut short. Bytes after the marker (a camera's trailer) are allowed, and a thumbnail's
/// markers come before the main image's scans.
pub fn jpeg_is_cut_short(bytes: &[u8]) -> bool {
    let last = |marker: u8| bytes.windows(2).rposition(|w| w == [0xff, marker]);
    !matches!((last(0xda), last(0xd9)), (Some(scan), Some(end)) if end > scan)
}

/// Encodes already tone-mapped linear values in [0, 1] as an sRGB 8-bit PNG.
pub fn encode_png(image: &HdrImage, out: &mut (impl std::io::Write + std::io::Seek)) -> Result<(), String> {
    let bytes: Vec<u8> =
        image.pixels().iter().flat_map(|p| p.map(|c| (linear_to_srgb(c) * 255.0 + 0.5) as u8)).collect();
    let buf = image::RgbImage::from_raw(image.width() as u32, image.height() as u32, bytes)
        .ok_or("bad PNG buffer")?;
    buf.write_to(out, image::ImageFormat::Png).map_err(|e| e.to_string())
}

/// The width and height in a PNG or JPEG header, read without the pixels, as stored (before
/// any EXIF turn).
pub fn size(path: &std::path::Path, what: &str) -> Result<(u64, u64)> {
    let reader = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| Error::io(path, &e))?;
    dimensions(reader, what)
}

/// The size [`size`] gives, of a PNG or JPEG held in memory.
pub fn size_in(bytes: &[u8], what: &str) -> Result<(u64, u64)> {
    let reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::invalid(what, format!("unreadable image: {e}")))?;
    dimensions(reader, what)
}

fn dimensions<R: std::io::BufRead + std::io::Seek>(
    reader: image::ImageReader<R>,
    what: &str,
) -> Result<(u64, u64)> {
    let (w, h) = reader.into_dimensions().map_err(|e| image_error(what, "unreadable image", e))?;
    Ok((w as u64, h as u64))
}
