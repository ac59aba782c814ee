//! A bracket's photo as the camera stored it: 8- or 16-bit RGB codes, not yet light.

use relume_probe::{Error, Result};

/// An RGB photo of integer codes, row-major, three per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Photo {
    width: usize,
    height: usize,
    bits: u8,
    codes: Vec<u16>,
}

impl Photo {
    /// A photo from its codes; each must fit in `bits` (8 or 16).
    pub fn new(width: usize, height: usize, bits: u8, codes: Vec<u16>) -> Result<Photo> {
        if bits != 8 && bits != 16 {
            return Err(Error::not_supported("photo", format!("{bits}-bit codes (8 and 16 are)")));
        }
        if width == 0 || height == 0 || codes.len() != width * height * 3 {
            return Err(Error::invalid(
                "photo",
                format!("{} codes do not make a {width}x{height} RGB photo", codes.len()),
            ));
        }
        let max = ((1u32 << bits) - 1) as u16;
        // The largest code, chunk by chunk in parallel: a max reduction vectorises, where a
        // search that stops at the first bad code does not.
        let largest = {
            use relume_probe::par::prelude::*;
            codes.par_chunks(1 << 16).map(|c| c.iter().fold(0, |m, &v| m.max(v))).max().unwrap_or(0)
        };
        if largest > max {
            return Err(Error::invalid("photo", format!("a code passes {max}, the largest of {bits} bits")));
        }
        Ok(Photo { width, height, bits, codes })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Bits per code: 8 or 16.
    pub fn bits(&self) -> u8 {
        self.bits
    }
    /// The largest code.
    pub fn max_code(&self) -> u16 {
        ((1u32 << self.bits) - 1) as u16
    }
    /// R, G, B codes, pixel after pixel.
    pub fn codes(&self) -> &[u16] {
        &self.codes
    }
    /// The codes of pixel `(x, y)`.
    pub fn pixel(&self, x: usize, y: usize) -> [u16; 3] {
        let i = 3 * (y * self.width + x);
        [self.codes[i], self.codes[i + 1], self.codes[i + 2]]
    }

    /// An 8-bit grey value per pixel (Ward's weights 54, 183, 19 over 256), for alignment.
    pub fn grey(&self) -> Vec<u8> {
        use relume_probe::par::prelude::*;
        let shift = self.bits - 8;
        self.codes
            .par_chunks(3)
            .map(|p| {
                let [r, g, b] = [p[0] >> shift, p[1] >> shift, p[2] >> shift].map(u32::from);
                ((54 * r + 183 * g + 19 * b) >> 8) as u8
            })
            .collect()
    }

    /// The mean code over every channel of every pixel, as a share of the largest code.
    pub fn brightness(&self) -> f64 {
        let sum: u64 = self.codes.iter().map(|&c| u64::from(c)).sum();
        sum as f64 / (self.codes.len().max(1) as f64 * f64::from(self.max_code()))
    }

    /// A 64-bit FNV-1a digest of the codes, to tell identical photos apart cheaply.
    pub fn digest(&self) -> u64 {
        self.codes
            .iter()
            .fold(0xcbf2_9ce4_8422_2325u64, |h, &c| (h ^ u64::from(c)).wrapping_mul(0x100_0000_01b3))
    }
}

/// Reads a JPEG, PNG or TIFF photo, refusing one with more than `max_pixels` before decoding
/// it. Grey photos become RGB; alpha is dropped; float images are refused (they are light
/// already, not codes).
#[cfg(feature = "decode")]
pub fn read(path: &std::path::Path, max_pixels: u64) -> Result<Photo> {
    use image::{ColorType, ImageReader};
    let what = path.display();
    let open = || -> Result<ImageReader<std::io::BufReader<std::fs::File>>> {
        let reader = ImageReader::open(path).map_err(|e| Error::io(path, &e))?;
        reader.with_guessed_format().map_err(|e| Error::io(path, &e))
    };
    let (w, h) = open()?.into_dimensions().map_err(|e| decode_error(path, &e))?;
    if u64::from(w) * u64::from(h) > max_pixels {
        return Err(Error::too_large(what, u64::from(w), u64::from(h), max_pixels));
    }
    if open()?.format() == Some(image::ImageFormat::Jpeg) {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, &e))?;
        if relume_probe::io::ldr::jpeg_is_cut_short(&bytes) {
            // The decoders would fill the missing rows with grey and say nothing.
            let cut_short = relume_probe::io::ldr::JPEG_CUT_SHORT;
            return Err(Error::new(what, relume_probe::ErrorKind::Truncated, cut_short));
        }
        if let Some(photo) = read_ycbcr_jpeg(&bytes)? {
            return Ok(photo);
        }
    }
    let mut reader = open()?;
    reader.no_limits();
    let image = reader.decode().map_err(|e| decode_error(path, &e))?;
    let (width, height) = (w as usize, h as usize);
    match image.color() {
        ColorType::L8 | ColorType::La8 | ColorType::Rgb8 | ColorType::Rgba8 => {
            let codes = image.into_rgb8().into_raw().into_iter().map(u16::from).collect();
            Photo::new(width, height, 8, codes)
        }
        ColorType::L16 | ColorType::La16 | ColorType::Rgb16 | ColorType::Rgba16 => {
            Photo::new(width, height, 16, image.into_rgb16().into_raw())
        }
        other => {
            Err(Error::not_supported(what, format!("{other:?} pixels; brackets are 8- or 16-bit photos")))
        }
    }
}

/// A colour JPEG's codes from the Y, Cb and Cr it stores, converted to RGB with a dither of
/// up to half a code before rounding; `None` for a JPEG that stores something else (grey,
/// CMYK, RGB). Blue is Y + 1.772 (Cb − 128): from integer Y and Cb its fraction is fixed, and
/// a decoder that rounds it the same way at every pixel of one colour (libjpeg does, and
/// `image`) leaves a dark bluish sky's blue codes up to 0.4 of a code high. Dithered, each code
/// is right on average, as the response recovery's patch means need: on the capture test's
/// JPEG brackets, blue's recovered response 6.7% → 1.3% off at code 10. A file zune-jpeg
/// refuses is left to `image`, which says what is wrong with it.
#[cfg(feature = "decode")]
fn read_ycbcr_jpeg(bytes: &[u8]) -> Result<Option<Photo>> {
    use relume_probe::par::prelude::*;
    use zune_core::{bytestream::ZCursor, colorspace::ColorSpace, options::DecoderOptions};
    // As `image` sets it up, but for the colour space out.
    let options = DecoderOptions::default()
        .set_strict_mode(false)
        .set_max_width(usize::MAX)
        .set_max_height(usize::MAX)
        .jpeg_set_out_colorspace(ColorSpace::YCbCr);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    if decoder.decode_headers().is_err() || decoder.input_colorspace() != Some(ColorSpace::YCbCr) {
        return Ok(None);
    }
    let Ok(ycbcr) = decoder.decode() else { return Ok(None) };
    let Some((width, height)) = decoder.dimensions() else { return Ok(None) };
    let stored_as_asked = decoder.output_colorspace() == Some(ColorSpace::YCbCr);
    if !stored_as_asked || width == 0 || ycbcr.len() != width * height * 3 {
        return Ok(None);
    }
    let tables = Conversion::new();
    let mut codes = vec![0u16; ycbcr.len()];
    let row = 3 * width;
    codes.par_chunks_mut(row).zip(ycbcr.par_chunks(row)).enumerate().for_each(|(y, (out, stored))| {
        tables.convert_row(stored, out, y * row);
    });
    Photo::new(width, height, 8, codes).map(Some)
}

/// JFIF's full-range YCbCr to RGB in 16.16 fixed point, as libjpeg tabulates it, with a dither
/// of up to half a code added before the rounding.
#[cfg(feature = "decode")]
struct Conversion {
    r_cr: [i32; 256],
    g_cb: [i32; 256],
    g_cr: [i32; 256],
    b_cb: [i32; 256],
    dither: Vec<i32>,
}

/// The dither repeats every this many codes; not a multiple of 3, so the channels take turns.
#[cfg(feature = "decode")]
const DITHER_PERIOD: usize = 4096;

#[cfg(feature = "decode")]
impl Conversion {
    fn new() -> Conversion {
        let one = f64::from(1 << 16);
        let table = |factor: f64| std::array::from_fn(|c| (factor * (c as f64 - 128.0) * one).round() as i32);
        // The golden-ratio sequence frac(kφ) − 0.5, spread evenly over [−0.5, 0.5) and
        // unrelated to any colour's fraction; its first two again at the end, so that a
        // pixel's three never wrap.
        let dither = (0..DITHER_PERIOD as u64 + 2)
            .map(|k| k % DITHER_PERIOD as u64)
            .map(|k| ((k.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 48) as i32) - (1 << 15))
            .collect();
        Conversion {
            r_cr: table(1.402),
            g_cb: table(-0.344_136),
            g_cr: table(-0.714_136),
            b_cb: table(1.772),
            dither,
        }
    }

    /// One row of Y, Cb, Cr as RGB codes; `first` is the row's first code's place in the photo.
    fn convert_row(&self, stored: &[u8], out: &mut [u16], first: usize) {
        let code = |v: i32| (v >> 16).clamp(0, 255) as u16;
        let mut at = first % DITHER_PERIOD;
        for (o, p) in out.chunks_exact_mut(3).zip(stored.chunks_exact(3)) {
            // Half a code added here, so that the shift rounds.
            let y = (i32::from(p[0]) << 16) + (1 << 15);
            let (cb, cr) = (usize::from(p[1]), usize::from(p[2]));
            let d = &self.dither[at..at + 3];
            o[0] = code(y + self.r_cr[cr] + d[0]);
            o[1] = code(y + self.g_cb[cb] + self.g_cr[cr] + d[1]);
            o[2] = code(y + self.b_cb[cb] + d[2]);
            at += 3;
            if at >= DITHER_PERIOD {
                at -= DITHER_PERIOD;
            }
        }
    }
}

#[cfg(feature = "decode")]
fn decode_error(path: &std::path::Path, e: &image::ImageError) -> Error {
    use relume_probe::ErrorKind;
    match e {
        image::ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::new(path.display(), ErrorKind::Truncated, "the file ends early")
        }
        image::ImageError::IoError(io) => Error::io(path, io),
        image::ImageError::Unsupported(u) => Error::not_supported(path.display(), u.to_string()),
        other => Error::invalid(path.display(), format!("not a readable photo: {other}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_must_fit_their_depth() {
        assert!(Photo::new(1, 1, 8, vec![255, 0, 256]).is_err());
        assert!(Photo::new(1, 1, 12, vec![0; 3]).is_err());
        assert!(Photo::new(2, 1, 8, vec![0; 3]).is_err());
        let p = Photo::new(1, 1, 16, vec![65535, 65535, 65535]).unwrap();
        // Ward's weights sum to 256: white stays white.
        assert_eq!(p.grey(), vec![255]);
    }
}
