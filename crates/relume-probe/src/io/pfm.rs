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

/// Image rows per band that one task decodes: about a mebibyte of the file.
fn band_rows(row_bytes: usize) -> usize {
    ((1 << 20) / row_bytes.max(1)).max(1)
}

/// The checks of a header against the pixel limit and the data there is, and the image's
/// width, height and bytes per stored row.
fn layout(header: &Header, what: &str, max_pixels: u64, data_len: usize) -> Result<(usize, usize, usize)> {
    let (w, h, channels) = (header.width, header.height, header.channels);
    if w.saturating_mul(h) > max_pixels {
        return Err(Error::too_large(what, w, h, max_pixels));
    }
    let (w, h) = (w as usize, h as usize);
    let need = w * h * channels * 4;
    if data_len < need {
        return Err(Error::new(
            what,
            ErrorKind::Truncated,
            format!("truncated: {w}x{h}x{channels} floats need {need} bytes, found {data_len}"),
        ));
    }
    Ok((w, h, w * channels * 4))
}

/// Decodes the stored rows in `data` into the image rows `out`, `width` pixels each. A PFM
/// stores its rows bottom first, so `data`'s last row is `out`'s first.
fn decode_rows(data: &[u8], out: &mut [[f32; 3]], width: usize, header: &Header) {
    let (channels, little) = (header.channels, header.little);
    let row_bytes = width * channels * 4;
    let rows = out.len() / width.max(1);
    let read = |b: &[u8]| {
        let b = [b[0], b[1], b[2], b[3]];
        if little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) }
    };
    for (k, row) in out.chunks_mut(width).enumerate() {
        let stored = &data[(rows - 1 - k) * row_bytes..][..row_bytes];
        for (p, v) in row.iter_mut().zip(stored.chunks_exact(4 * channels)) {
            *p = if channels == 3 { [read(v), read(&v[4..]), read(&v[8..])] } else { [read(v); 3] };
        }
    }
}

/// Decodes a .pfm held in memory.
pub fn decode(bytes: &[u8], what: &str, max_pixels: u64) -> Result<HdrImage> {
    let header = header(bytes, what)?;
    let data = bytes.get(header.data..).unwrap_or(&[]);
    let (w, h, row_bytes) = layout(&header, what, max_pixels, data.len())?;
    let mut pixels = vec![[0.0f32; 3]; w * h];
    let band = band_rows(row_bytes);
    // Bands of rows in parallel; the band of image rows from `top` is stored from `h - top - n`.
    pixels.par_chunks_mut(band * w).enumerate().for_each(|(b, out)| {
        let n = out.len() / w;
        let first = h - b * band - n;
        decode_rows(&data[first * row_bytes..(first + n) * row_bytes], out, w, &header);
    });
    HdrImage::new(w, h, pixels)
}

/// Reads a .pfm file straight into its image: each band of rows is read from the file into a
/// buffer of its task's and decoded from there, so the file's bytes are never held whole (a
/// 4096² float texture is 201 MB, as much again as its image). Errors as [`decode`]'s.
#[cfg(all(unix, feature = "parallel"))]
pub fn read(path: &std::path::Path, what: &str, max_pixels: u64) -> Result<HdrImage> {
    use std::os::unix::fs::FileExt;
    let io = |e: std::io::Error| Error::io(path, &e);
    let file = std::fs::File::open(path).map_err(io)?;
    let len = usize::try_from(file.metadata().map_err(io)?.len()).unwrap_or(usize::MAX);
    let mut prefix = vec![0u8; len.min(super::HEADER_PREFIX)];
    file.read_exact_at(&mut prefix, 0).map_err(io)?;
    let header = header(&prefix, what)?;
    let (w, h, row_bytes) = layout(&header, what, max_pixels, len.saturating_sub(header.data))?;
    let mut pixels = vec![[0.0f32; 3]; w * h];
    let band = band_rows(row_bytes);
    pixels.par_chunks_mut(band * w).enumerate().try_for_each_init(Vec::new, |buffer, (b, out)| {
        let n = out.len() / w;
        let first = h - b * band - n;
        buffer.resize(n * row_bytes, 0);
        file.read_exact_at(buffer, (header.data + first * row_bytes) as u64).map_err(io)?;
        decode_rows(buffer, out, w, &header);
        Ok::<(), Error>(())
    })?;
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
