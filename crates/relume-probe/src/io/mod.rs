//! Reading and writing probe images: Radiance .hdr, OpenEXR, PFM, and PNG/JPEG.
//!
//! Readers take the whole file into memory once and decode from the bytes, so every format
//! reports truncation the same way. Writers go through [`write_atomically`], so a failed write
//! never leaves a partial file behind, and a device or FIFO is written into, not replaced.

#[cfg(feature = "exr")]
pub mod exr;
#[cfg(feature = "hdr")]
pub mod hdr;
#[cfg(feature = "ldr")]
pub mod ldr;
#[cfg(feature = "pfm")]
pub mod pfm;

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::color::{Chromaticities, Tonemap};
use crate::error::{Error, Result};
use crate::image::HdrImage;
use crate::mapping::Mapping;
use crate::probe::LatLongConvention;

/// The sample type an EXR is written with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PixelType {
    /// 32-bit float.
    #[default]
    F32,
    /// 16-bit half float.
    F16,
}

/// The error for a format this build leaves out.
#[allow(dead_code)]
fn without(what: &str, feature: &str) -> Error {
    Error::not_supported(what, format!("relume-probe was built without its `{feature}` feature"))
}

/// A file format relume reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Radiance RGBE.
    Hdr,
    /// OpenEXR.
    Exr,
    /// Portable float map.
    Pfm,
    /// PNG, sRGB-decoded.
    Png,
    /// JPEG, sRGB-decoded.
    Jpeg,
    /// TIFF of 8- or 16-bit samples, sRGB-decoded, as a photo or a texture export stores them.
    Tiff,
    /// TIFF of 32-bit float samples, linear: what a file's first bytes cannot tell from
    /// [`Format::Tiff`], so known once it is decoded.
    TiffFloat,
}

impl Format {
    /// The lower-case name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Format::Hdr => "hdr",
            Format::Exr => "exr",
            Format::Pfm => "pfm",
            Format::Png => "png",
            Format::Jpeg => "jpeg",
            Format::Tiff | Format::TiffFloat => "tiff",
        }
    }

    /// Whether the format stores linear radiance.
    pub fn is_hdr(self) -> bool {
        matches!(self, Format::Hdr | Format::Exr | Format::Pfm | Format::TiffFloat)
    }

    /// The format a file's first bytes announce.
    pub fn sniff(bytes: &[u8]) -> Option<Format> {
        if bytes.starts_with(b"#?") {
            Some(Format::Hdr)
        } else if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
            Some(Format::Exr)
        } else if bytes.starts_with(b"PF") || bytes.starts_with(b"Pf") {
            Some(Format::Pfm)
        } else if bytes.starts_with(&[0x89, b'P', b'N', b'G']) {
            Some(Format::Png)
        } else if bytes.starts_with(&[0xff, 0xd8]) {
            Some(Format::Jpeg)
        } else if bytes.starts_with(b"II*\0") || bytes.starts_with(b"MM\0*") {
            Some(Format::Tiff)
        } else {
            None
        }
    }

    /// The format an output path's extension asks for.
    pub fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "hdr" | "rgbe" | "pic" => Some(Format::Hdr),
            "exr" => Some(Format::Exr),
            "pfm" => Some(Format::Pfm),
            "png" => Some(Format::Png),
            "jpg" | "jpeg" => Some(Format::Jpeg),
            "tif" | "tiff" => Some(Format::Tiff),
            _ => None,
        }
    }
}

/// What to do with a file whose primaries are not Rec.709: an EXR's `chromaticities`, a
/// Radiance file's `PRIMARIES=`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ChromaticityPolicy {
    /// Keep the stored RGB, as Blender does.
    #[default]
    Keep,
    /// Convert to linear Rec.709 primaries with a D65 white (Bradford adaptation).
    ConvertToRec709,
}

/// Options for [`read_image`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReadOptions {
    /// Refuse images with more pixels than this, before allocating them.
    pub max_pixels: u64,
    /// Handling of EXR chromaticities.
    pub chromaticities: ChromaticityPolicy,
    /// The EXR layer to read (a part's name, or a channel prefix such as Blender's
    /// `ViewLayer.Combined`); `None` reads the plain RGB one.
    pub layer: Option<String>,
}

/// The default pixel limit: 16384 × 8192.
pub const DEFAULT_MAX_PIXELS: u64 = 16384 * 8192;

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions { max_pixels: DEFAULT_MAX_PIXELS, chromaticities: ChromaticityPolicy::Keep, layer: None }
    }
}

/// A decoded image with what its file said about it.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// Linear RGB pixels.
    pub image: HdrImage,
    /// The file's format.
    pub format: Format,
    /// The mapping the file's metadata names (the EXR `envmap` attribute).
    pub envmap: Option<Mapping>,
    /// The lat-long convention the file's metadata names, where relume wrote one other than
    /// OpenEXR's (the EXR `relumeConvention` attribute).
    pub convention: Option<LatLongConvention>,
    /// The primaries the file declares, if any.
    pub chromaticities: Option<Chromaticities>,
    /// Things a user should know, such as clipped LDR pixels; the caller decides how to show them.
    pub warnings: Vec<String>,
}

/// Reads an image of any supported format, recognised by its first bytes.
pub fn read_image(path: &Path, options: &ReadOptions) -> Result<Loaded> {
    let what = path.display().to_string();
    let (format, w, h) = read_dimensions(path)?;
    // From the header alone: an image too large is refused before its body is read.
    if w.saturating_mul(h) > options.max_pixels {
        return Err(Error::too_large(&what, w, h, options.max_pixels));
    }
    if let Some(image) = read_streamed(path, format, &what, options) {
        return Ok(Loaded {
            image: image?,
            format,
            envmap: None,
            convention: None,
            chromaticities: None,
            warnings: Vec::new(),
        });
    }
    let bytes = read_file(path).map_err(|e| Error::io(path, &e))?;
    decode_image(&bytes, &what, options)
}

/// A PFM read band by band from its file, where the platform reads at offsets from threads;
/// `None` for other formats, which decode from the whole file's bytes.
#[cfg(all(unix, feature = "parallel", feature = "pfm"))]
fn read_streamed(path: &Path, format: Format, what: &str, options: &ReadOptions) -> Option<Result<HdrImage>> {
    (format == Format::Pfm).then(|| pfm::read(path, what, options.max_pixels))
}

#[cfg(not(all(unix, feature = "parallel", feature = "pfm")))]
fn read_streamed(_: &Path, _: Format, _: &str, _: &ReadOptions) -> Option<Result<HdrImage>> {
    None
}

/// A whole file's bytes. A large one is read in pieces in parallel: reading a file the page
/// cache holds is mostly faulting in the new buffer's pages, and threads share that out (a
/// 50 MB float texture: 44 → 28 ms on two threads).
fn read_file(path: &Path) -> std::io::Result<Vec<u8>> {
    #[cfg(all(unix, feature = "parallel"))]
    {
        use crate::par::prelude::*;
        use std::io::Read;
        use std::os::unix::fs::FileExt;
        // Files of two pieces or more are read a piece per task.
        const READ_PIECE: usize = 1 << 22;
        let mut file = File::open(path)?;
        let len = usize::try_from(file.metadata()?.len()).unwrap_or(usize::MAX);
        if len >= 2 * READ_PIECE {
            let mut bytes = vec![0u8; len];
            bytes
                .par_chunks_mut(READ_PIECE)
                .enumerate()
                .try_for_each(|(i, piece)| file.read_exact_at(piece, (i * READ_PIECE) as u64))?;
            // Whatever was appended since is read too, as a plain read would.
            std::io::Seek::seek(&mut file, std::io::SeekFrom::Start(len as u64))?;
            file.read_to_end(&mut bytes)?;
            return Ok(bytes);
        }
    }
    std::fs::read(path)
}

/// How much of a file [`read_dimensions`] reads for the formats whose header has no fixed size.
const HEADER_PREFIX: usize = 1 << 16;

/// An image file's format and the width and height its header states, read without its body.
/// For an EXR, the larger of its data and display windows.
pub fn read_dimensions(path: &Path) -> Result<(Format, u64, u64)> {
    let what = path.display().to_string();
    if path.is_dir() {
        return Err(Error::invalid(&what, "is a directory, not an image file"));
    }
    let mut prefix = Vec::with_capacity(HEADER_PREFIX);
    let file = File::open(path).map_err(|e| Error::io(path, &e))?;
    // A pipe gives its bytes once: the header read here would be gone when the body is read.
    if file.metadata().is_ok_and(|m| !m.is_file()) {
        return Err(Error::not_supported(
            &what,
            "is a pipe or a device, not a file: its header is read before its body; save it to a file",
        ));
    }
    std::io::Read::read_to_end(&mut std::io::Read::take(file, HEADER_PREFIX as u64), &mut prefix)
        .map_err(|e| Error::io(path, &e))?;
    sized(&prefix, Whole::File(path), &what)
}

/// An image's format and the width and height its header states, from the image's bytes
/// held in memory, as [`read_dimensions`] gives them for a file: the size of an image that a
/// container (a .glb) carries, known before it is decoded.
///
/// ```
/// let pfm = b"PF\n640 480\n-1.0\n";
/// let (format, w, h) = relume_probe::io::decode_dimensions(pfm, "in memory")?;
/// assert_eq!((format, w, h), (relume_probe::io::Format::Pfm, 640, 480));
/// # Ok::<(), relume_probe::Error>(())
/// ```
pub fn decode_dimensions(bytes: &[u8], what: &str) -> Result<(Format, u64, u64)> {
    sized(&bytes[..bytes.len().min(HEADER_PREFIX)], Whole::Bytes(bytes), what)
}

/// Where a header that has no fixed size is read in full: a file, or bytes in memory. Only
/// EXR and LDR headers read it.
#[derive(Clone, Copy)]
#[cfg_attr(not(any(feature = "exr", feature = "ldr")), allow(dead_code))]
enum Whole<'a> {
    File(&'a Path),
    Bytes(&'a [u8]),
}

/// The format and size of the image whose first bytes are `prefix`.
fn sized(prefix: &[u8], whole: Whole, what: &str) -> Result<(Format, u64, u64)> {
    if prefix.is_empty() {
        return Err(Error::invalid(what, "empty file"));
    }
    let format = Format::sniff(prefix).ok_or_else(|| {
        Error::invalid(what, "unknown image format (not .hdr, .exr, .pfm, PNG, JPEG or TIFF)")
    })?;
    let (w, h) = match format {
        Format::Hdr => hdr_size(prefix, what)?,
        Format::Pfm => pfm_size(prefix, what)?,
        Format::Exr => exr_size(whole, what)?,
        Format::Png | Format::Jpeg | Format::Tiff | Format::TiffFloat => ldr_size(whole, what)?,
    };
    Ok((format, w, h))
}

#[cfg(feature = "hdr")]
fn hdr_size(prefix: &[u8], what: &str) -> Result<(u64, u64)> {
    hdr::size(prefix, what)
}

#[cfg(not(feature = "hdr"))]
fn hdr_size(_: &[u8], what: &str) -> Result<(u64, u64)> {
    Err(without(what, "hdr"))
}

#[cfg(feature = "pfm")]
fn pfm_size(prefix: &[u8], what: &str) -> Result<(u64, u64)> {
    pfm::size(prefix, what)
}

#[cfg(not(feature = "pfm"))]
fn pfm_size(_: &[u8], what: &str) -> Result<(u64, u64)> {
    Err(without(what, "pfm"))
}

#[cfg(feature = "exr")]
fn exr_size(whole: Whole, what: &str) -> Result<(u64, u64)> {
    match whole {
        Whole::File(path) => exr::size(path, what),
        Whole::Bytes(bytes) => exr::size_in(std::io::Cursor::new(bytes), what),
    }
}

#[cfg(not(feature = "exr"))]
fn exr_size(_: Whole, what: &str) -> Result<(u64, u64)> {
    Err(without(what, "exr"))
}

#[cfg(feature = "ldr")]
fn ldr_size(whole: Whole, what: &str) -> Result<(u64, u64)> {
    match whole {
        Whole::File(path) => ldr::size(path, what),
        Whole::Bytes(bytes) => ldr::size_in(bytes, what),
    }
}

#[cfg(not(feature = "ldr"))]
fn ldr_size(_: Whole, what: &str) -> Result<(u64, u64)> {
    Err(without(what, "ldr"))
}

/// Decodes an image held in memory; `what` names it in errors.
///
/// ```
/// use relume_probe::io::{ReadOptions, decode_image};
///
/// // A 2 × 1 colour PFM, little-endian (negative scale), bottom row first.
/// let mut bytes = b"PF\n2 1\n-1.0\n".to_vec();
/// for v in [0.5f32, 1.0, 2.0, 4.0, 8.0, 16.0] {
///     bytes.extend_from_slice(&v.to_le_bytes());
/// }
/// let loaded = decode_image(&bytes, "in memory", &ReadOptions::default())?;
/// assert_eq!(loaded.image.get(1, 0), [4.0, 8.0, 16.0]);
/// // A truncated file is an error that names it, never a panic.
/// assert!(decode_image(&bytes[..20], "in memory", &ReadOptions::default()).is_err());
/// # Ok::<(), relume_probe::Error>(())
/// ```
pub fn decode_image(bytes: &[u8], what: &str, options: &ReadOptions) -> Result<Loaded> {
    if bytes.is_empty() {
        return Err(Error::invalid(what, "empty file"));
    }
    let format = Format::sniff(bytes).ok_or_else(|| {
        Error::invalid(what, "unknown image format (not .hdr, .exr, .pfm, PNG, JPEG or TIFF)")
    })?;
    let mut warnings = Vec::new();
    let (mut envmap, mut convention) = (None, None);
    let mut chromaticities = None;
    let mut format = format;
    let image = match format {
        Format::Hdr => {
            let (image, primaries) = decode_hdr(bytes, what, options, &mut warnings)?;
            chromaticities = primaries;
            image
        }
        Format::Pfm => decode_pfm(bytes, what, options)?,
        Format::Exr => {
            let decoded = decode_exr(bytes, what, options, &mut warnings)?;
            (envmap, convention, chromaticities) =
                (decoded.envmap, decoded.convention, decoded.chromaticities);
            decoded.image
        }
        Format::Png | Format::Jpeg | Format::Tiff | Format::TiffFloat => {
            let (image, linear) = decode_ldr(bytes, what, options, &mut warnings)?;
            if linear {
                format = Format::TiffFloat;
            }
            image
        }
    };
    Ok(Loaded { image, format, envmap, convention, chromaticities, warnings })
}

/// The six file paths of a `cube-faces` pattern: `{face}` replaced by `px nx py ny pz nz`.
pub fn cube_face_paths(pattern: &Path) -> Result<Vec<PathBuf>> {
    let text = pattern.to_string_lossy();
    if !text.contains("{face}") {
        return Err(Error::invalid(
            pattern.display(),
            "a cube-faces path must contain {face}, such as sky_{face}.exr",
        ));
    }
    Ok(crate::mapping::FACE_NAMES.iter().map(|f| PathBuf::from(text.replace("{face}", f))).collect())
}

/// Reads the six square faces a `cube-faces` pattern names into one image, the faces stacked
/// top to bottom in face order (the [`Mapping::CubeFaces`] layout). Returns it with the paths.
pub fn read_cube_faces(pattern: &Path, options: &ReadOptions) -> Result<(Loaded, Vec<PathBuf>)> {
    let paths = cube_face_paths(pattern)?;
    let mut faces = Vec::with_capacity(6);
    for p in &paths {
        faces.push(read_image(p, options)?);
    }
    let n = faces[0].image.width();
    for (f, p) in faces.iter().zip(&paths) {
        if f.image.width() != n || f.image.height() != n {
            return Err(Error::new(
                p.display(),
                crate::ErrorKind::WrongShape,
                format!(
                    "cube faces must all be square and {n}x{n}, this one is {}x{}",
                    f.image.width(),
                    f.image.height()
                ),
            ));
        }
    }
    let mut pixels = Vec::with_capacity(6 * n * n);
    let mut warnings = Vec::new();
    for f in &faces {
        pixels.extend_from_slice(f.image.pixels());
        warnings.extend(f.warnings.iter().cloned());
    }
    let first = faces.swap_remove(0);
    Ok((Loaded { image: HdrImage::new(n, 6 * n, pixels)?, warnings, envmap: None, ..first }, paths))
}

/// The six faces of an image in the [`Mapping::CubeFaces`] layout (faces stacked), in face
/// order.
pub fn split_cube_faces(image: &HdrImage, what: &str) -> Result<Vec<HdrImage>> {
    let n = image.width();
    if image.height() != 6 * n {
        return Err(Error::new(
            what,
            crate::ErrorKind::WrongShape,
            format!("a {}x{} image is not six stacked square faces", image.width(), image.height()),
        ));
    }
    (0..6).map(|i| HdrImage::new(n, n, image.pixels()[i * n * n..(i + 1) * n * n].to_vec())).collect()
}

/// Writes an image in the [`Mapping::CubeFaces`] layout (six faces stacked) as the six files
/// `pattern` names, each written atomically.
pub fn write_cube_faces(pattern: &Path, image: &HdrImage, options: &WriteOptions) -> Result<()> {
    let faces = split_cube_faces(image, &pattern.display().to_string())?;
    let face_options = WriteOptions { mapping: None, ..*options };
    for (face, path) in faces.iter().zip(cube_face_paths(pattern)?) {
        write_image(&path, face, &face_options)?;
    }
    Ok(())
}

#[cfg(feature = "hdr")]
fn decode_hdr(
    bytes: &[u8],
    what: &str,
    options: &ReadOptions,
    warnings: &mut Vec<String>,
) -> Result<(HdrImage, Option<Chromaticities>)> {
    let (mut image, header) = hdr::decode(bytes, what, options.max_pixels)?;
    let primaries = header.primaries.and_then(|c| described(c, warnings));
    if let Some(c) = primaries {
        apply_primaries(&mut image, c, options.chromaticities, what, warnings)?;
    }
    Ok((image, primaries))
}

#[cfg(not(feature = "hdr"))]
fn decode_hdr(
    _: &[u8],
    what: &str,
    _: &ReadOptions,
    _: &mut Vec<String>,
) -> Result<(HdrImage, Option<Chromaticities>)> {
    Err(without(what, "hdr"))
}

/// Primaries that describe a colour space, or `None` for those that do not. All zeros is a
/// placeholder for "unspecified", which every Poly Haven .hdr here carries (most of them say
/// Photoshop made them), and it stays silent; any other set without a colour space is a
/// warning.
#[cfg(any(feature = "hdr", feature = "exr"))]
fn described(c: Chromaticities, warnings: &mut Vec<String>) -> Option<Chromaticities> {
    if c.to_rec709_matrix().is_some() {
        return Some(c);
    }
    let placeholder = [c.red, c.green, c.blue, c.white].iter().flatten().all(|&v| v == 0.0);
    if !placeholder {
        warnings.push(format!(
            "primaries (red {:?}, green {:?}, blue {:?}, white {:?}) describe no colour space; the RGB is taken as Rec.709",
            c.red, c.green, c.blue, c.white
        ));
    }
    None
}

/// A file's primaries `c` by `policy`: the stored RGB kept with a warning, or converted to
/// Rec.709; nothing when they are Rec.709 already.
#[cfg(any(feature = "hdr", feature = "exr"))]
fn apply_primaries(
    image: &mut HdrImage,
    c: Chromaticities,
    policy: ChromaticityPolicy,
    what: &str,
    warnings: &mut Vec<String>,
) -> Result<()> {
    if c.is_rec709() {
        return Ok(());
    }
    match policy {
        ChromaticityPolicy::Keep => warnings.push(format!(
            "primaries are not Rec.709 (red {:?}, green {:?}, blue {:?}, white {:?}); the stored RGB is kept",
            c.red, c.green, c.blue, c.white
        )),
        ChromaticityPolicy::ConvertToRec709 => {
            let m = c.to_rec709_matrix().ok_or_else(|| Error::invalid(what, "degenerate chromaticities"))?;
            for p in image.pixels_mut() {
                let v = m * glam::DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                *p = [v.x as f32, v.y as f32, v.z as f32];
            }
        }
    }
    Ok(())
}

#[cfg(feature = "pfm")]
fn decode_pfm(bytes: &[u8], what: &str, options: &ReadOptions) -> Result<HdrImage> {
    pfm::decode(bytes, what, options.max_pixels)
}

#[cfg(not(feature = "pfm"))]
fn decode_pfm(_: &[u8], what: &str, _: &ReadOptions) -> Result<HdrImage> {
    Err(without(what, "pfm"))
}

/// An EXR image and what its header says of it.
struct ExrDecoded {
    image: HdrImage,
    /// Its `envmap` mapping.
    envmap: Option<Mapping>,
    /// Its lat-long convention, where relume wrote one.
    convention: Option<LatLongConvention>,
    /// Its primaries, where not Rec. 709's.
    chromaticities: Option<Chromaticities>,
}

#[cfg(feature = "exr")]
fn decode_exr(
    bytes: &[u8],
    what: &str,
    options: &ReadOptions,
    warnings: &mut Vec<String>,
) -> Result<ExrDecoded> {
    let (mut image, info) = exr::decode(bytes, what, options.max_pixels, options.layer.as_deref())?;
    warnings.extend(info.warnings.iter().cloned());
    let primaries = info.chromaticities.and_then(|c| described(c, warnings));
    if let Some(c) = primaries {
        apply_primaries(&mut image, c, options.chromaticities, what, warnings)?;
    }
    Ok(ExrDecoded { image, envmap: info.envmap, convention: info.convention, chromaticities: primaries })
}

#[cfg(not(feature = "exr"))]
fn decode_exr(_: &[u8], what: &str, _: &ReadOptions, _: &mut Vec<String>) -> Result<ExrDecoded> {
    Err(without(what, "exr"))
}

/// An LDR image, sRGB-decoded, or a float TIFF, linear; and whether it was the latter.
#[cfg(feature = "ldr")]
fn decode_ldr(
    bytes: &[u8],
    what: &str,
    options: &ReadOptions,
    warnings: &mut Vec<String>,
) -> Result<(HdrImage, bool)> {
    let ldr = ldr::decode(bytes, what, options.max_pixels)?;
    if let Some(o) = ldr.orientation {
        warnings.push(format!("turned upright as its EXIF orientation says ({o:?})"));
    }
    if ldr.clipped > 0 {
        warnings.push(format!(
            "{} pixels are clipped at the LDR maximum: their radiance, and so the probe's energy, is lost",
            ldr.clipped
        ));
    }
    Ok((ldr.image, ldr.linear))
}

#[cfg(not(feature = "ldr"))]
fn decode_ldr(_: &[u8], what: &str, _: &ReadOptions, _: &mut Vec<String>) -> Result<(HdrImage, bool)> {
    Err(without(what, "ldr"))
}

/// How an image is written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WriteOptions {
    /// EXR sample type.
    pub pixel_type: PixelType,
    /// Mapping recorded in EXR metadata.
    pub mapping: Option<Mapping>,
    /// The map's convention (the rotation its file frame has from the world's), recorded in EXR
    /// metadata where not OpenEXR's.
    pub convention: LatLongConvention,
    /// Exposure in stops, for PNG/JPEG previews only.
    pub exposure: f32,
    /// Tone curve, for PNG/JPEG previews only.
    pub tonemap: Tonemap,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            pixel_type: PixelType::F32,
            mapping: None,
            convention: LatLongConvention::OpenExr,
            exposure: 0.0,
            tonemap: Tonemap::Aces,
        }
    }
}

/// The largest finite half-float value.
pub const HALF_MAX: f32 = 65504.0;

/// Writes `image` in the format its extension names, atomically. HDR formats store linear
/// values and refuse non-finite pixels; PNG/JPEG store a preview: exposure, then tone map, then
/// sRGB.
pub fn write_image(path: &Path, image: &HdrImage, options: &WriteOptions) -> Result<()> {
    let format = writable_format(path, image, options)?;
    write_atomically(path, |out| encode(format, image, options, out))
}

/// Encodes `image` into `out` as the format `path`'s extension names, checked as
/// [`write_image`] checks it: for a caller that stages several outputs itself.
pub fn encode_image(
    path: &Path,
    image: &HdrImage,
    options: &WriteOptions,
    out: &mut BufWriter<File>,
) -> Result<()> {
    let format = writable_format(path, image, options)?;
    encode(format, image, options, out)
        .map_err(|reason| Error::invalid(path.display(), format!("write failed: {reason}")))
}

/// The format `path` asks for, if this build writes it and `image` can be stored in it.
pub fn writable_format(path: &Path, image: &HdrImage, options: &WriteOptions) -> Result<Format> {
    let what = path.display().to_string();
    let format = output_format(path)?;
    if format.is_hdr() {
        let bad = image.bad_pixels();
        if bad.nan + bad.inf > 0 {
            return Err(Error::invalid(
                &what,
                format!("refusing to write {} non-finite pixels", bad.nan + bad.inf),
            ));
        }
    }
    if format == Format::Exr && options.pixel_type == PixelType::F16 {
        // Half overflows to infinity above its largest value; a sun can be brighter than that.
        use crate::par::prelude::*;
        let above =
            |p: &[f32; 3]| (p[0].abs() > HALF_MAX) | (p[1].abs() > HALF_MAX) | (p[2].abs() > HALF_MAX);
        let over = image.pixels().par_iter().with_min_len(1 << 14).filter(|p| above(p)).count();
        if over > 0 {
            return Err(Error::invalid(
                &what,
                format!("{over} pixels exceed half's largest value {HALF_MAX}: write float samples instead"),
            ));
        }
    }
    Ok(format)
}

/// The image format an output path's extension names, if this build writes it: .exr, .hdr,
/// .pfm or .png. Checked before any work, so that a run does not end on a bad name.
pub fn output_format(path: &Path) -> Result<Format> {
    let what = path.display().to_string();
    let format = Format::from_extension(path)
        .ok_or_else(|| Error::invalid(&what, "unknown output format: use .exr, .hdr, .pfm or .png"))?;
    if format == Format::Jpeg {
        return Err(Error::invalid(&what, "JPEG output is not offered; write a .png preview"));
    }
    if matches!(format, Format::Tiff | Format::TiffFloat) {
        return Err(Error::invalid(&what, "TIFF output is not offered; write an .exr, or a .png preview"));
    }
    let feature = match format {
        Format::Hdr => cfg!(feature = "hdr").then_some(()).ok_or("hdr"),
        Format::Pfm => cfg!(feature = "pfm").then_some(()).ok_or("pfm"),
        Format::Exr => cfg!(feature = "exr").then_some(()).ok_or("exr"),
        Format::Png | Format::Jpeg | Format::Tiff | Format::TiffFloat => {
            cfg!(feature = "ldr").then_some(()).ok_or("ldr")
        }
    };
    feature.map_err(|f| without(&what, f))?;
    Ok(format)
}

/// Encodes `image` as `format` into `out`; the caller has checked that the format is built in.
#[allow(unused_variables)]
fn encode(
    format: Format,
    image: &HdrImage,
    options: &WriteOptions,
    out: &mut BufWriter<File>,
) -> Result<(), String> {
    match format {
        #[cfg(feature = "hdr")]
        Format::Hdr => hdr::encode(image, out).map_err(|e| e.to_string()),
        #[cfg(feature = "pfm")]
        Format::Pfm => pfm::encode(image, out).map_err(|e| e.to_string()),
        #[cfg(feature = "exr")]
        Format::Exr => exr::encode(image, (options.mapping, options.convention), options.pixel_type, out),
        #[cfg(feature = "ldr")]
        Format::Png => ldr::encode_png(&preview(image, options.exposure, options.tonemap), out),
        _ => Err(format!("{} output is not built in", format.name())),
    }
}

/// Exposure, then the tone curve, per channel: a display-referred linear image in [0, 1].
pub fn preview(image: &HdrImage, exposure: f32, tonemap: Tonemap) -> HdrImage {
    let gain = exposure.exp2();
    let mut out = image.clone();
    for p in out.pixels_mut() {
        *p = p.map(|c| tonemap.apply(c * gain));
    }
    out
}

static TEMP_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// The temporary file an output is written to before it is renamed into place:
/// `.STEM.tmp-PID-N` in the output's folder, so that a stale one names its process.
pub fn temp_path(path: &Path) -> Result<PathBuf> {
    let what = path.display().to_string();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path.file_name().ok_or_else(|| Error::invalid(&what, "output path has no file name"))?;
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    Ok(dir.join(format!(".{}.tmp-{}-{n}", temp_stem(&name.to_string_lossy()), std::process::id())))
}

/// The part of an output's file name that its temporary and lock files carry: the name, cut
/// to [`TEMP_STEM`] bytes, so that theirs stay within the 255 bytes a file name may have.
pub fn temp_stem(name: &str) -> &str {
    let mut end = name.len().min(TEMP_STEM);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    &name[..end]
}

/// The most bytes of an output's name that [`temp_stem`] keeps: room for `.`, `.tmp-`, a
/// process id and a counter.
pub const TEMP_STEM: usize = 200;

/// The process that made `file_name`, when it is a temporary file of the output `name` as
/// [`temp_path`] names them.
pub fn temp_owner(file_name: &str, name: &str) -> Option<u32> {
    let rest = file_name.strip_prefix('.')?.strip_prefix(temp_stem(name))?.strip_prefix(".tmp-")?;
    let (pid, n) = rest.split_once('-')?;
    n.parse::<u64>().ok()?;
    pid.parse().ok()
}

/// Where an output goes, and how its temporary file gets there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Destination {
    /// A file at this path: the output's own, or a symlink's target, so that the link stays.
    /// Its temporary file, beside it, is renamed over it.
    File(PathBuf),
    /// A device or FIFO (`/dev/null`, `/dev/stdout` on a pipe or a terminal): a rename would
    /// replace the node itself, so its temporary file, in the system's temporary folder, is
    /// copied into it. A socket is one too, and fails to open when delivered.
    Stream,
}

impl Destination {
    /// Where the output `path` goes: an existing node that is neither a file nor a folder is
    /// a stream; anything else is a file, at the end of its symlinks.
    pub fn of(path: &Path) -> Destination {
        match std::fs::metadata(path) {
            Ok(m) if !m.is_file() && !m.is_dir() => Destination::Stream,
            _ => Destination::File(resolved(path)),
        }
    }

    /// The temporary file the output `path` is staged in: see [`temp_path`].
    pub fn temp_path(&self, path: &Path) -> Result<PathBuf> {
        match self {
            Destination::File(target) => temp_path(target),
            Destination::Stream => {
                temp_path(&std::env::temp_dir().join(path.file_name().unwrap_or_default()))
            }
        }
    }

    /// Moves the staged `temp` into place for the output `path`: renamed over the file, or
    /// copied into the stream and removed.
    pub fn deliver(&self, temp: &Path, path: &Path) -> std::io::Result<()> {
        match self {
            Destination::File(target) => std::fs::rename(temp, target),
            Destination::Stream => {
                let mut to = std::fs::OpenOptions::new().write(true).open(path)?;
                std::io::copy(&mut File::open(temp)?, &mut to)?;
                to.flush()?;
                std::fs::remove_file(temp)
            }
        }
    }
}

/// `path` with its symlinks followed, to a target that need not exist yet: `/dev/stdout`
/// redirected to a file is that file, and with stdout closed it is `/proc/self/fd/1`, whose
/// folder takes no files.
fn resolved(path: &Path) -> PathBuf {
    let mut p = path.to_path_buf();
    // As many links as Linux follows.
    for _ in 0..40 {
        match std::fs::read_link(&p) {
            Ok(target) => {
                let folder = p.parent().map(Path::to_path_buf).unwrap_or_default();
                p = folder.join(target);
            }
            Err(_) => break,
        }
    }
    p
}

/// Runs `write` on a temporary file, then moves it into place as its [`Destination`] says. On
/// any failure the temporary file is removed and `path` is left as it was; errors name `path`,
/// not the temporary file.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), String>,
) -> Result<()> {
    let what = path.display().to_string();
    let destination = Destination::of(path);
    let temp = destination.temp_path(path)?;
    let file = File::create(&temp).map_err(|e| Error::io(path, &e))?;
    let mut out = BufWriter::new(file);
    let result = write(&mut out)
        .map_err(|reason| Error::invalid(&what, format!("write failed: {reason}")))
        .and_then(|()| out.flush().map_err(|e| Error::io(path, &e)))
        .and_then(|()| out.get_ref().sync_all().map_err(|e| Error::io(path, &e)));
    drop(out);
    match result.and_then(|()| destination.deliver(&temp, path).map_err(|e| Error::io(path, &e))) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&temp);
            Err(e)
        }
    }
}
