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
        if codes.iter().any(|&c| c > max) {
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
