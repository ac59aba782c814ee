//! Memory known before it is spent: each command's peak estimated from the sizes in its inputs'
//! headers, refused above `--max-memory` with what would make it fit, and the measured peak
//! reported beside the estimate.
//!
//! The per-texel and per-pixel costs are the arrays each stage holds at once, counted from the
//! code and checked against measured peaks (`/proc/self/status` VmHWM) in
//! `the_delight_memory_estimate_is_within_a_quarter_of_the_measured_peak`.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use relume_raster::LoadOptions;
use serde::Serialize;

/// A byte count as people write it: `512M`, `2G`, `1.5G`, `800000000`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bytes(pub u64);

/// Parses `--max-memory`.
pub fn bytes(text: &str) -> Result<Bytes, String> {
    let t = text.trim();
    let (number, unit) = t.split_at(t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len()));
    let scale = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 1.0,
        "K" | "KB" | "KIB" => 1024.0,
        "M" | "MB" | "MIB" => 1024.0 * 1024.0,
        "G" | "GB" | "GIB" => 1024.0 * 1024.0 * 1024.0,
        "T" | "TB" | "TIB" => 1024.0f64.powi(4),
        _ => return Err("expected a size such as 512M, 2G or 1.5G".into()),
    };
    match number.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(Bytes((v * scale) as u64)),
        _ => Err("expected a positive size such as 512M, 2G or 1.5G".into()),
    }
}

impl std::fmt::Display for Bytes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let b = self.0 as f64;
        if b >= 1024.0 * 1024.0 * 1024.0 {
            write!(f, "{:.1} GB", b / (1024.0 * 1024.0 * 1024.0))
        } else {
            write!(f, "{:.0} MB", b / (1024.0 * 1024.0))
        }
    }
}

/// A field of `/proc/meminfo` or `/proc/self/status` in bytes (Linux; `None` elsewhere).
fn proc_field(file: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(file).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: u64 = line[key.len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kb * 1024)
}

/// The default limit: three quarters of physical memory, or 8 GB where it cannot be read.
pub fn default_limit() -> Bytes {
    Bytes(proc_field("/proc/meminfo", "MemTotal:").map_or(8 << 30, |total| total / 4 * 3))
}

/// The peak resident memory of this process so far, where the system says (Linux).
pub fn peak_resident() -> Option<u64> {
    proc_field("/proc/self/status", "VmHWM:")
}

/// A run's memory, as its report gives it.
#[derive(Clone, Debug, Serialize)]
pub struct MemoryReport {
    /// Estimated from the inputs' headers before the run.
    pub estimated_bytes: u64,
    /// Measured at the end (peak resident), where the system says.
    pub peak_bytes: Option<u64>,
    /// The limit the estimate was held to.
    pub limit_bytes: u64,
}

impl MemoryReport {
    /// The report of a run estimated at `estimate` under `limit`, measured now.
    pub fn now(estimate: u64, limit: Bytes) -> MemoryReport {
        MemoryReport { estimated_bytes: estimate, peak_bytes: peak_resident(), limit_bytes: limit.0 }
    }
}

/// The process before any work: the binary, its threads, the allocator.
const BASE: u64 = 12 << 20;

/// What an input costs: its peak while it is read and decoded, and what it holds afterwards.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Cost {
    /// Bytes while it is read.
    pub reading: u64,
    /// Bytes it holds once read.
    pub held: u64,
}

impl std::ops::Add for Cost {
    type Output = Cost;
    fn add(self, o: Cost) -> Cost {
        Cost { reading: self.reading.saturating_add(o.reading), held: self.held.saturating_add(o.held) }
    }
}

impl std::iter::Sum for Cost {
    fn sum<I: Iterator<Item = Cost>>(iter: I) -> Cost {
        iter.fold(Cost::default(), |a, b| a + b)
    }
}

/// An RGB image of `f32` per pixel.
pub const IMAGE_PER_PIXEL: u64 = 12;

/// Decoding holds at most the file and, per pixel, two float copies: the decoder's samples
/// (an EXR's channels, a PFM's rows) and the RGB image. PFM and Radiance take one copy and
/// the file; this bound covers both.
const DECODE_PER_PIXEL: u64 = 24;

/// A probe holds its image and, while it is prefiltered, the exact reference's sources
/// (direction, solid angle, vector solid angle and radiance) over its downsampled levels:
/// measured at 38 bytes a pixel for an 8192 x 4096 probe by every method, so 40.
const PROBE_PER_PIXEL: u64 = IMAGE_PER_PIXEL + 28;

/// An input image's cost, from its header and its size on disk; nothing when unreadable (the
/// read itself will say why).
pub fn image(path: &Path) -> Cost {
    // A header may claim 2·10⁹ × 2·10⁹ pixels: the cost saturates, and the check refuses it.
    TextureSize::file(path).cost()
}

/// A texture's size from its header, before it is read: an image file's, or for a .glb or
/// .gltf the base-colour image of the primitives the mesh flags pick, which the file is read
/// whole to find.
pub struct TextureSize<'a> {
    path: &'a Path,
    /// Width and height; `None` when unreadable (the read will say why).
    size: Option<(u64, u64)>,
    /// Whether the image is carried inside a glTF.
    embedded: bool,
}

impl<'a> TextureSize<'a> {
    /// The size of the texture `path` names, read as `mesh` picks a glTF's primitives.
    pub fn of(path: &'a Path, mesh: &LoadOptions) -> TextureSize<'a> {
        match relume_raster::base_color(path, mesh) {
            Ok(Some(relume_raster::BaseColor { image: Some((bytes, _mime)), .. })) => {
                let what = path.display().to_string();
                let size = relume_probe::io::decode_dimensions(&bytes, &what).ok().map(|(_, w, h)| (w, h));
                TextureSize { path, size, embedded: true }
            }
            _ => TextureSize::file(path),
        }
    }

    /// The size of the image file `path`.
    fn file(path: &'a Path) -> TextureSize<'a> {
        let size = relume_probe::io::read_dimensions(path).ok().map(|(_, w, h)| (w, h));
        TextureSize { path, size, embedded: false }
    }

    /// Its pixels; 0 when unreadable.
    pub fn pixels(&self) -> u64 {
        self.size.map_or(0, |(w, h)| w.saturating_mul(h))
    }

    /// What reading it costs. A glTF's file and the image's bytes copied out of it are held
    /// while the image decodes.
    pub fn cost(&self) -> Cost {
        let file = std::fs::metadata(self.path).map_or(0, |m| m.len());
        let file = if self.embedded { file.saturating_mul(2) } else { file };
        Cost {
            reading: file.saturating_add(DECODE_PER_PIXEL.saturating_mul(self.pixels())),
            held: IMAGE_PER_PIXEL.saturating_mul(self.pixels()),
        }
    }

    /// Refuses an image a glTF carries whose header states more than `max_pixels`, as its
    /// decoding would, before an estimate is built on it. An image file is refused by
    /// [`refuse_oversized`].
    pub fn refuse_oversized(&self, max_pixels: u64) -> Result<()> {
        match self.size {
            Some((w, h)) if self.embedded && w.saturating_mul(h) > max_pixels => {
                let what = crate::inputs::embedded_name(self.path);
                Err(relume_probe::Error::too_large(what, w, h, max_pixels).into())
            }
            _ => Ok(()),
        }
    }

    /// Its file and size in words for a message: "Duck.glb (512x512)".
    pub fn named(&self) -> String {
        match self.size {
            Some((w, h)) => format!("{} ({w}x{h})", self.path.display()),
            None => self.path.display().to_string(),
        }
    }
}

/// The texels of an atlas of the textures `pages`, `gap` texels apart, as
/// [`relume_raster::atlas_size`] lays it out; one page is its own texture. The margins that
/// repeat a page where its UV islands cross its border are counted as one texel: they are as
/// wide as the islands reach, which only the mesh tells.
pub fn atlas_texels(pages: &[TextureSize], gap: u64) -> u64 {
    if let [one] = pages {
        return one.pixels();
    }
    let sizes: Vec<(usize, usize)> =
        pages.iter().filter_map(|p| p.size).map(|(w, h)| (w as usize, h as usize)).collect();
    let (w, h) = relume_raster::atlas_size(&sizes, gap as usize);
    (w as u64).saturating_mul(h as u64)
}

/// A probe's cost, over its files (six for cube faces).
pub fn probe(files: &[PathBuf]) -> Cost {
    files.iter().map(|f| Cost { held: PROBE_PER_PIXEL.saturating_mul(pixels(f)), ..image(f) }).sum()
}

/// An image's size from its header, in words for a message: "a.exr (4096x2048)".
pub fn named_size(path: &Path) -> String {
    match relume_probe::io::read_dimensions(path) {
        Ok((_, w, h)) => format!("{} ({w}x{h})", path.display()),
        Err(_) => path.display().to_string(),
    }
}

/// Refuses any of `files` whose header states more than `max_pixels`, as reading it would: an
/// estimate built on such a size would name another input as the one too large.
pub fn refuse_oversized(
    files: impl IntoIterator<Item = impl AsRef<Path>>,
    max_pixels: u64,
) -> anyhow::Result<()> {
    for f in files {
        let f = f.as_ref();
        if let Ok((_, w, h)) = relume_probe::io::read_dimensions(f)
            && w.saturating_mul(h) > max_pixels
        {
            return Err(relume_probe::Error::too_large(f.display(), w, h, max_pixels).into());
        }
    }
    Ok(())
}

/// Pixels of an image from its header; 0 when unreadable.
pub fn pixels(path: &Path) -> u64 {
    relume_probe::io::read_dimensions(path).map_or(0, |(_, w, h)| w.saturating_mul(h))
}

/// A mesh per triangle while it is read: an OBJ's corners (36 bytes), its parsed lists and the
/// mesh built beside them (measured at 87 bytes a triangle on a 1.28M-triangle OBJ, at its
/// load's peak).
const MESH_READING_PER_TRIANGLE: u64 = 96;

/// A mesh per triangle once read: its triangle (12 bytes) and about half a vertex of 32
/// (measured at 45).
const MESH_PER_TRIANGLE: u64 = 48;

/// The visibility pass's occluders per triangle at their build's peak: the triangles (48
/// bytes), normals, both BVHs and the builder's working arrays (measured at 270 bytes a
/// triangle, 345 MB for 1.28M triangles). Held through the pass: less once built (110), but
/// the texels' work starts beside the build.
const OCCLUDERS_PER_TRIANGLE: u64 = 280;

/// The rasteriser per triangle, beside the texels: each triangle's set-up (120 bytes) and its
/// place in a band's list.
const RASTER_PER_TRIANGLE: u64 = 128;

/// A mesh file's size before it is read: its bytes and its triangles, of every part.
#[derive(Clone, Copy, Debug)]
pub struct MeshSize {
    bytes: u64,
    triangles: u64,
    /// Whether it is a glTF, whose file is held while its buffers are read.
    gltf: bool,
}

impl MeshSize {
    /// The size of the mesh file `path`; no triangles when it cannot be counted (the read
    /// will say why).
    pub fn of(path: &Path) -> MeshSize {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        MeshSize {
            bytes: std::fs::metadata(path).map_or(0, |m| m.len()),
            triangles: relume_raster::triangle_count(path).unwrap_or(0),
            gltf: matches!(ext.as_str(), "gltf" | "glb"),
        }
    }

    /// Reading it: an OBJ a line at a time, a glTF's file and its buffers' copy whole; then the
    /// mesh.
    pub fn cost(&self) -> Cost {
        let file = if self.gltf { self.bytes.saturating_mul(2) } else { 0 };
        Cost {
            reading: file.saturating_add(MESH_READING_PER_TRIANGLE.saturating_mul(self.triangles)),
            held: MESH_PER_TRIANGLE.saturating_mul(self.triangles),
        }
    }

    /// The occluders the visibility pass builds over every triangle of the file, a part's
    /// faces and the rest alike. They outweigh the rasteriser's set-ups, which go before.
    pub fn occluders(&self) -> Cost {
        Cost { reading: 0, held: OCCLUDERS_PER_TRIANGLE.saturating_mul(self.triangles) }
    }

    /// [`MeshSize::occluders`] of the faces `input` picks: where they are a part, the whole
    /// file is read beside it to build them.
    pub fn occluders_of(&self, input: &crate::args::MeshInput) -> Cost {
        if input.part_flags().is_empty() { self.occluders() } else { self.occluders() + self.cost() }
    }

    /// The rasteriser's set-ups of its triangles, held while the texels are drawn.
    pub fn rasterising(&self) -> Cost {
        Cost { reading: 0, held: RASTER_PER_TRIANGLE.saturating_mul(self.triangles) }
    }
}

/// What tracing the shadows of `pages` of `mesh` adds: the occluders, over every triangle of
/// the file, and where one page is a part picked out of it, the whole file read beside it to
/// build them. Several pages are the whole file already.
pub fn traced_against(mesh: &MeshSize, pages: &[crate::inputs::PageInput]) -> Cost {
    match pages {
        [one] => mesh.occluders_of(&one.input),
        _ => mesh.occluders(),
    }
}

/// A mesh's cost to read and hold ([`MeshSize::cost`]).
pub fn mesh(path: &Path) -> Cost {
    MeshSize::of(path).cost()
}

/// The UV raster per texel: coverage, triangle, position, normal, and the overlap and gutter
/// flags.
pub const RASTER_PER_TEXEL: u64 = 4 + 4 + 12 + 12 + 1 + 1;

/// The gutter's flags while it grows: where it started, what is filled, what is queued.
pub const GUTTER_PER_TEXEL: u64 = 3;

/// The albedo solve per texel beyond the raster it takes: the status. The raster's normals
/// become E/π and then the albedo, and its coverage the confidence, in place; a mirror ball's
/// rim share adds 4 bytes, and a kept E/π (with the captured interreflection) 12. Checked
/// against the measured peak in
/// `the_delight_memory_estimate_is_within_a_quarter_of_the_measured_peak`.
pub const SOLVE_PER_TEXEL: u64 = 1;

/// The raster's positions, which delight makes only for the mesh's own shadows and light, and
/// frees before the solve.
pub const POSITION_PER_TEXEL: u64 = 12;

/// E/π per texel, kept beside the albedo when the captured interreflection is reported.
pub const KEPT_IRRADIANCE_PER_TEXEL: u64 = 12;

/// The visibility pass per texel: class, blocked light and unblocked luminance kept (17), the
/// classification's answers while it runs (28), and for traced texels their masks of blocked
/// samples (80 bytes for about 600 samples, kept for a quarter of them to lend) and answers.
pub const VISIBILITY_PER_TEXEL: u64 = 17 + 28 + 20 + 40;

/// Delighting's interreflection per texel: the transport's texels between gather points with
/// their four corners (36), and while it is built each traced texel's corners (40); then the
/// gathered light, its untrusted share and the clipped texels' light (32) once those are gone.
pub const INTERREFLECTION_PER_TEXEL: u64 = 36 + 40;

/// Relighting's bounces per texel: the transport as above (36), and the direct, current, next
/// and gathered radiance (48) once its construction's corners are gone.
pub const BOUNCES_PER_TEXEL: u64 = 36 + 48;

/// Relighting per texel: the relit texture and the covered texels' irradiance.
pub const RELIGHT_PER_TEXEL: u64 = 12 + 12;

/// A camera film per pixel and panel: its image, coverage, depth and hit buffers (40), and its
/// share of the joined view and the preview (12).
pub const FILM_PER_PIXEL: u64 = 40 + 12;

/// A run's estimate, and what it is for, to refuse it with.
pub struct Estimate {
    /// Bytes at the peak.
    pub bytes: u64,
    /// What dominates it, in words ("a 16384x16384 texture").
    pub what: String,
    /// What would make it fit, in words.
    pub advice: String,
}

impl Estimate {
    /// A run that reads its inputs (`inputs.reading`, all at once at worst) and then works
    /// with what they hold and `working` bytes more: its peak is the larger, plus the process.
    pub fn new(inputs: Cost, working: u64, what: String, advice: String) -> Estimate {
        Estimate {
            bytes: BASE.saturating_add(inputs.reading.max(inputs.held.saturating_add(working))),
            what,
            advice,
        }
    }

    /// Refuses the run when it would need more than `limit`.
    pub fn check(&self, limit: Bytes) -> Result<()> {
        if self.bytes > limit.0 {
            bail!(
                "{} needs about {} of memory, more than --max-memory {}; {}",
                self.what,
                Bytes(self.bytes),
                limit,
                self.advice
            );
        }
        Ok(())
    }
}

/// The smallest side worth advising: below it the output is no longer of any use.
const SMALLEST_SIDE: u64 = 64;

/// The texture side whose per-texel cost fits `limit` beside what `inputs` hold, rounded down
/// to a power of two; `None` below [`SMALLEST_SIDE`].
pub fn side_that_fits(limit: Bytes, inputs: Cost, per_texel: u64) -> Option<u64> {
    let room = limit.0.saturating_sub(inputs.held.saturating_add(BASE)) / per_texel.max(1);
    let side = (room as f64).sqrt() as u64;
    (side >= SMALLEST_SIDE).then(|| 1 << (63 - side.leading_zeros()))
}

/// What would make a run fit whose size grows with a side: the largest side that does, in
/// the words `sized` gives it, or where none of use does, what the inputs hold.
pub fn advice(limit: Bytes, inputs: Cost, per_texel: u64, sized: impl FnOnce(u64) -> String) -> String {
    match side_that_fits(limit, inputs, per_texel) {
        Some(side) => sized(side),
        None => format!(
            "not even a side of {SMALLEST_SIDE} fits beside what it reads and keeps (about {}); raise --max-memory",
            Bytes(BASE.saturating_add(inputs.held))
        ),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn sizes_parse_as_people_write_them() {
        use super::{Bytes, bytes};
        assert_eq!(bytes("2G"), Ok(Bytes(2 << 30)));
        assert_eq!(bytes("512M"), Ok(Bytes(512 << 20)));
        assert_eq!(bytes("1.5g"), Ok(Bytes(3 << 29)));
        assert_eq!(bytes("1000"), Ok(Bytes(1000)));
        assert!(bytes("-2G").is_err() && bytes("2X").is_err() && bytes("").is_err());
        assert_eq!(super::side_that_fits(Bytes(1 << 30), super::Cost::default(), 64), Some(2048));
        assert_eq!(super::side_that_fits(Bytes((12 << 20) + 100_000), super::Cost::default(), 64), None);
    }
}
