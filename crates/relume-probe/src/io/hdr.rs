//! Radiance RGBE (.hdr): flat, old-style and adaptive run-length scanlines.

use std::io::Write;

use crate::color::Chromaticities;
use crate::error::{Error, ErrorKind, Result};
use crate::image::HdrImage;

/// The header fields relume acts on.
#[derive(Clone, Debug, PartialEq)]
pub struct HdrHeader {
    /// Product of every `EXPOSURE=` line; pixel values were divided by it.
    pub exposure: f32,
    /// Product of every `COLORCORR=` line, per channel; pixel values were divided by it.
    pub color_correction: [f32; 3],
    /// The `PRIMARIES=` line, when there is one: without it, the file is taken as Rec.709.
    pub primaries: Option<Chromaticities>,
}

/// The header, the size and the scanline order: what comes before the pixels.
struct Layout {
    header: HdrHeader,
    width: usize,
    height: usize,
    flip_x: bool,
    flip_y: bool,
    /// Offset of the first scanline.
    start: usize,
}

/// Decodes a whole .hdr file held in memory.
pub fn decode(bytes: &[u8], what: &str, max_pixels: u64) -> Result<(HdrImage, HdrHeader)> {
    let layout = parse_header(bytes, what)?;
    let (w, h) = (layout.width, layout.height);
    if (w as u64).saturating_mul(h as u64) > max_pixels {
        return Err(Error::too_large(what, w as u64, h as u64, max_pixels));
    }
    // Even the best RLE needs 2 bytes per 127 pixels of a channel; refuse impossible sizes early.
    if (bytes.len() - layout.start) * 128 < w * h / 2 {
        return Err(Error::new(
            what,
            ErrorKind::Truncated,
            format!("truncated: {} bytes cannot hold {w}x{h} pixels", bytes.len() - layout.start),
        ));
    }
    let mut scale = [0.0f32; 256];
    for (e, s) in scale.iter_mut().enumerate().skip(1) {
        *s = (e as f32 - 136.0).exp2();
    }
    let (exposure, corr) = (layout.header.exposure, layout.header.color_correction);
    let k = [1.0 / (exposure * corr[0]), 1.0 / (exposure * corr[1]), 1.0 / (exposure * corr[2])];
    let mut pixels = vec![[0.0f32; 3]; w * h];
    let mut rgbe = vec![0u8; 4 * w];
    let mut pos = layout.start;
    for row in 0..h {
        pos = read_scanline(bytes, pos, &mut rgbe, w)
            .map_err(|(kind, reason)| Error::new(what, kind, format!("{reason} in scanline {row} of {h}")))?;
        let y = if layout.flip_y { h - 1 - row } else { row };
        let out = &mut pixels[y * w..(y + 1) * w];
        for (x, px) in rgbe.chunks_exact(4).enumerate() {
            let s = scale[px[3] as usize];
            // Radiance's colr_color: the mantissa's centre, so truncating writers are unbiased.
            let v = [
                (px[0] as f32 + 0.5) * s * k[0],
                (px[1] as f32 + 0.5) * s * k[1],
                (px[2] as f32 + 0.5) * s * k[2],
            ];
            out[if layout.flip_x { w - 1 - x } else { x }] = if px[3] == 0 { [0.0; 3] } else { v };
        }
    }
    let image = HdrImage::new(w, h, pixels)?;
    Ok((image, layout.header))
}

/// The width and height a Radiance header states; `prefix` need hold the header only.
pub fn size(prefix: &[u8], what: &str) -> Result<(u64, u64)> {
    parse_header(prefix, what).map(|l| (l.width as u64, l.height as u64))
}

/// Reads the header lines, the resolution line and the scanline order.
fn parse_header(bytes: &[u8], what: &str) -> Result<Layout> {
    let mut pos = 0usize;
    let line = |pos: &mut usize| -> Result<&[u8]> {
        let rest = &bytes[*pos..];
        let end = rest
            .iter()
            .position(|&c| c == b'\n')
            .ok_or_else(|| Error::new(what, ErrorKind::Truncated, "truncated header"))?;
        *pos += end + 1;
        Ok(&rest[..end])
    };
    if !line(&mut pos)?.starts_with(b"#?") {
        return Err(Error::invalid(what, "not a Radiance file (no #? signature)"));
    }
    let mut header = HdrHeader { exposure: 1.0, color_correction: [1.0; 3], primaries: None };
    loop {
        if pos > 1 << 16 {
            return Err(Error::invalid(what, "header longer than 64 KiB"));
        }
        let l = std::str::from_utf8(line(&mut pos)?).unwrap_or("").trim();
        if l.is_empty() {
            break;
        }
        if resolution(l, what).is_ok() {
            return Err(Error::invalid(what, format!("no blank line ends the header before {l:?}")));
        }
        header_line(l, what, &mut header)?;
    }
    let res = std::str::from_utf8(line(&mut pos)?)
        .map_err(|_| Error::invalid(what, "bad resolution line"))?
        .to_owned();
    let (width, height, flip_x, flip_y) = resolution(&res, what)?;
    // Sizes past usize would wrap; the caller refuses them as too large.
    let (width, height) = (width.min(1 << 40) as usize, height.min(1 << 40) as usize);
    Ok(Layout { header, width, height, flip_x, flip_y, start: pos })
}

/// Acts on one header line: `FORMAT=`, `EXPOSURE=`, `COLORCORR=` and `PRIMARIES=`; others are
/// ignored.
fn header_line(l: &str, what: &str, header: &mut HdrHeader) -> Result<()> {
    if let Some(fmt) = l.strip_prefix("FORMAT=") {
        if fmt.trim() != "32-bit_rle_rgbe" {
            return Err(Error::not_supported(what, format!("pixel format {fmt:?} (only 32-bit_rle_rgbe)")));
        }
    } else if let Some(v) = l.strip_prefix("EXPOSURE=") {
        let e: f32 =
            v.trim().parse().map_err(|_| Error::invalid(what, format!("bad EXPOSURE value {v:?}")))?;
        if !(e.is_finite() && e > 0.0) {
            return Err(Error::invalid(what, format!("EXPOSURE must be positive, got {v}")));
        }
        header.exposure *= e;
    } else if let Some(v) = l.strip_prefix("COLORCORR=") {
        let vals: Vec<f32> = v.split_whitespace().filter_map(|t| t.parse().ok()).collect();
        if vals.len() != 3 || vals.iter().any(|c| !(c.is_finite() && *c > 0.0)) {
            return Err(Error::invalid(what, format!("bad COLORCORR value {v:?}")));
        }
        for c in 0..3 {
            header.color_correction[c] *= vals[c];
        }
    } else if let Some(v) = l.strip_prefix("PRIMARIES=") {
        let xy: Vec<f64> = v.split_whitespace().filter_map(|t| t.parse().ok()).collect();
        let &[rx, ry, gx, gy, bx, by, wx, wy] = xy.as_slice() else {
            return Err(Error::invalid(what, format!("bad PRIMARIES value {v:?}: eight chromaticities")));
        };
        if xy.iter().any(|c| !c.is_finite()) {
            return Err(Error::invalid(what, format!("bad PRIMARIES value {v:?}")));
        }
        header.primaries =
            Some(Chromaticities { red: [rx, ry], green: [gx, gy], blue: [bx, by], white: [wx, wy] });
    }
    Ok(())
}

/// The resolution line `-Y H +X W` (or one of its flips): width, height, flip x, flip y.
fn resolution(res: &str, what: &str) -> Result<(u64, u64, bool, bool)> {
    let tokens: Vec<&str> = res.split_whitespace().collect();
    if tokens.len() != 4 {
        return Err(Error::invalid(what, format!("bad resolution line {res:?}")));
    }
    let dim = |t: &str| -> Result<u64> {
        let v: i64 = t.parse().map_err(|_| Error::invalid(what, format!("bad size {t:?} in {res:?}")))?;
        if v <= 0 {
            return Err(Error::invalid(what, format!("size must be positive, got {v}")));
        }
        Ok(v as u64)
    };
    let (flip_y, flip_x) = match (tokens[0], tokens[2]) {
        ("-Y", "+X") => (false, false),
        ("+Y", "+X") => (true, false),
        ("-Y", "-X") => (false, true),
        ("+Y", "-X") => (true, true),
        _ => return Err(Error::not_supported(what, format!("scanline order {res:?} (transposed images)"))),
    };
    Ok((dim(tokens[3])?, dim(tokens[1])?, flip_x, flip_y))
}

/// Reads one scanline into `rgbe` (4 bytes per pixel, interleaved); returns the new offset.
fn read_scanline(
    bytes: &[u8],
    mut pos: usize,
    rgbe: &mut [u8],
    w: usize,
) -> Result<usize, (ErrorKind, String)> {
    let truncated = || (ErrorKind::Truncated, "truncated".to_string());
    let corrupt = |reason: &str| (ErrorKind::Invalid, reason.to_string());
    let head = bytes.get(pos..pos + 4).ok_or_else(truncated)?;
    if (8..0x8000).contains(&w) && head[0] == 2 && head[1] == 2 && head[2] & 0x80 == 0 {
        if ((head[2] as usize) << 8 | head[3] as usize) != w {
            return Err(corrupt("run-length scanline width does not match the image width"));
        }
        pos += 4;
        for c in 0..4 {
            let mut x = 0;
            while x < w {
                let count = *bytes.get(pos).ok_or_else(truncated)? as usize;
                pos += 1;
                if count > 128 {
                    let n = count - 128;
                    let v = *bytes.get(pos).ok_or_else(truncated)?;
                    pos += 1;
                    if x + n > w {
                        return Err(corrupt("run-length run overflows the scanline"));
                    }
                    for i in x..x + n {
                        rgbe[4 * i + c] = v;
                    }
                    x += n;
                } else {
                    if count == 0 || x + count > w {
                        return Err(corrupt("bad run-length literal count"));
                    }
                    let src = bytes.get(pos..pos + count).ok_or_else(truncated)?;
                    for (i, &v) in src.iter().enumerate() {
                        rgbe[4 * (x + i) + c] = v;
                    }
                    pos += count;
                    x += count;
                }
            }
        }
        return Ok(pos);
    }
    // Flat pixels, where (1, 1, 1, n) repeats the previous pixel n << shift times (old RLE).
    let mut x = 0;
    let mut shift = 0;
    while x < w {
        let p = bytes.get(pos..pos + 4).ok_or_else(truncated)?;
        pos += 4;
        if p[0] == 1 && p[1] == 1 && p[2] == 1 {
            if x == 0 {
                return Err(corrupt("old-style run before any pixel"));
            }
            let n = (p[3] as usize) << shift;
            if x + n > w || shift > 24 {
                return Err(corrupt("old-style run overflows the scanline"));
            }
            let prev = [rgbe[4 * x - 4], rgbe[4 * x - 3], rgbe[4 * x - 2], rgbe[4 * x - 1]];
            for i in x..x + n {
                rgbe[4 * i..4 * i + 4].copy_from_slice(&prev);
            }
            x += n;
            shift += 8;
        } else {
            rgbe[4 * x..4 * x + 4].copy_from_slice(p);
            x += 1;
            shift = 0;
        }
    }
    Ok(pos)
}

/// One float pixel as RGBE, truncating like Radiance's setcolr.
pub fn to_rgbe(p: [f32; 3]) -> [u8; 4] {
    let v = p[0].max(p[1]).max(p[2]);
    if v.is_nan() || v <= 1e-32 || !v.is_finite() {
        return [0; 4];
    }
    // v = m · 2^e with m in [0.5, 1).
    let e = v.log2().floor() as i32 + 1;
    let e = if v / (e as f32).exp2() >= 1.0 { e + 1 } else { e };
    if e + 128 > 255 {
        return [255, 255, 255, 255];
    }
    if e + 128 < 1 {
        return [0; 4];
    }
    let s = 256.0 / (e as f32).exp2();
    let c = |x: f32| (x.max(0.0) * s).min(255.0) as u8;
    [c(p[0]), c(p[1]), c(p[2]), (e + 128) as u8]
}

/// Writes `image` as run-length-encoded RGBE.
pub fn encode(image: &HdrImage, out: &mut impl Write) -> std::io::Result<()> {
    let (w, h) = (image.width(), image.height());
    write!(out, "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nSOFTWARE=relume\n\n-Y {h} +X {w}\n")?;
    let mut line = vec![0u8; 4 * w];
    let mut packed = Vec::with_capacity(5 * w + 4);
    for y in 0..h {
        for x in 0..w {
            line[4 * x..4 * x + 4].copy_from_slice(&to_rgbe(image.get(x, y)));
        }
        packed.clear();
        if !(8..0x8000).contains(&w) {
            out.write_all(&line)?;
            continue;
        }
        packed.extend_from_slice(&[2, 2, (w >> 8) as u8, (w & 0xff) as u8]);
        for c in 0..4 {
            let channel: Vec<u8> = (0..w).map(|x| line[4 * x + c]).collect();
            rle_channel(&channel, &mut packed);
        }
        out.write_all(&packed)?;
    }
    Ok(())
}

/// Adaptive RLE of one channel: runs of 4 or more become (128 + n, v), the rest literals.
fn rle_channel(data: &[u8], out: &mut Vec<u8>) {
    const MIN_RUN: usize = 4;
    let mut i = 0;
    while i < data.len() {
        // Find the next run of at least MIN_RUN equal bytes.
        let mut run_start = i;
        let mut run_len = 0;
        while run_start < data.len() {
            run_len = 1;
            while run_start + run_len < data.len()
                && run_len < 127
                && data[run_start + run_len] == data[run_start]
            {
                run_len += 1;
            }
            if run_len >= MIN_RUN {
                break;
            }
            run_start += run_len;
        }
        if run_start >= data.len() {
            run_len = 0;
        }
        // Literals up to the run, in pieces of at most 128.
        while i < run_start {
            let n = (run_start - i).min(128);
            out.push(n as u8);
            out.extend_from_slice(&data[i..i + n]);
            i += n;
        }
        if run_len >= MIN_RUN {
            out.push(128 + run_len as u8);
            out.push(data[run_start]);
            i = run_start + run_len;
        }
    }
}
