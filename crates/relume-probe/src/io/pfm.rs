//! Portable float map (.pfm): colour or grey, either byte order, rows bottom to top.

use std::io::Write;

use crate::error::{Error, ErrorKind, Result};
use crate::image::HdrImage;
use crate::par::prelude::*;

/// A PFM header: channels, width, height, whether little-endian, and where the data starts.
struct Header {
    channels: usize,
    width: u64,
    height: u64,
    little: bool,
    data: usize,
}

/// Reads the header, which is all `bytes` needs to hold.
fn header(bytes: &[u8], what: &str) -> Result<Header> {
    let mut pos = 0;
    let mut token = || -> Result<String> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos || pos - start > 64 {
            return Err(Error::invalid(what, "truncated or malformed PFM header"));
        }
        Ok(String::from_utf8_lossy(&bytes[start..pos]).into_owned())
    };
    let channels = match token()?.as_str() {
        "PF" => 3,
        "Pf" => 1,
        other => {
            return Err(Error::invalid(what, format!("not a PFM file (signature {other:?})")));
        }
    };
    let size = |t: String| -> Result<u64> {
        match t.parse::<i64>() {
            Ok(v) if v > 0 => Ok(v as u64),
            _ => Err(Error::invalid(what, format!("bad PFM size {t:?}"))),
        }
    };
    let width = size(token()?)?;
    let height = size(token()?)?;
    let scale_text = token()?;
    let scale: f32 =
        scale_text.parse().map_err(|_| Error::invalid(what, format!("bad PFM scale {scale_text:?}")))?;
    if !scale.is_finite() || scale == 0.0 {
        return Err(Error::invalid(what, format!("PFM scale must be finite and non-zero, got {scale_text}")));
    }
    // Exactly one whitespace byte separates the header from the data.
    Ok(Header { channels, width, height, little: scale < 0.0, data: pos + 1 })
}

/// The width and height a PFM header states; `prefix` need hold the header only.
pub fn size(prefix: &[u8], what: &str) -> Result<(u64, u64)> {
    header(prefix, what).map(|h| (h.width, h.height))
}

/// Decodes a .pfm held in memory.
pub fn decode(bytes: &[u8], what: &str, max_pixels: u64) -> Result<HdrImage> {
    let Header { channels, width: w, height: h, little, data: pos } = header(bytes, what)?;
    if w.saturating_mul(h) > max_pixels {
        return Err(Error::too_large(what, w, h, max_pixels));
    }
    let (w, h) = (w as usize, h as usize);
    let need = w * h * channels * 4;
    let data = bytes.get(pos..).unwrap_or(&[]);
    if data.len() < need {
        return Err(Error::new(
            what,
            ErrorKind::Truncated,
            format!("truncated: {w}x{h}x{channels} floats need {need} bytes, found {}", data.len()),
        ));
    }
    let read = |i: usize| {
        let b = [data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]];
        if little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) }
    };
    let mut pixels = vec![[0.0f32; 3]; w * h];
    // Rows in parallel; the first stored row is the bottom of the image.
    pixels.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let row = h - 1 - y;
        for (x, p) in out.iter_mut().enumerate() {
            let i = (row * w + x) * channels;
            *p = if channels == 3 { [read(i), read(i + 1), read(i + 2)] } else { [read(i); 3] };
        }
    });
    HdrImage::new(w, h, pixels)
}

/// Writes a little-endian colour PFM.
pub fn encode(image: &HdrImage, out: &mut impl Write) -> std::io::Result<()> {
    let (w, h) = (image.width(), image.height());
    write!(out, "PF\n{w} {h}\n-1.0\n")?;
    let mut row_bytes = Vec::with_capacity(12 * w);
    for y in (0..h).rev() {
        row_bytes.clear();
        for x in 0..w {
            for c in image.get(x, y) {
                row_bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        out.write_all(&row_bytes)?;
    }
    Ok(())
}
