//! Reading what commands take: probes, meshes, textures and masks, each with its file's name
//! on every error, and rasterising the mesh at the texture's size.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use relume_probe::io::{self, ChromaticityPolicy, Loaded, ReadOptions};
use relume_probe::{BadPixels, HdrImage, LatLongConvention, Mapping, Probe, Rotation, luminance};
use relume_raster::{LoadOptions, Mesh, NormalSource, RasterOptions, UvRange, UvRaster};

use crate::args::{ChromaticitiesArg, ImageInput, MeshInput, NormalsArg, ProbeInput};

/// A probe read from the command line, with what the file said about itself.
pub struct LoadedProbe {
    /// The probe, rotated and scaled into the world.
    pub probe: Probe,
    /// The file's format.
    pub format: io::Format,
    /// The primaries the file declares.
    pub chromaticities: Option<relume_probe::color::Chromaticities>,
    /// What the reader noticed.
    pub warnings: Vec<String>,
    /// NaN, Inf and negative pixels as read, before any sanitising.
    pub bad: BadPixels,
    /// How many pixels `--sanitize` set to 0.
    pub sanitized: usize,
    /// The files read (six for cube faces).
    pub files: Vec<PathBuf>,
}

/// What to do with pixels that are not radiance, unless `--sanitize` zeroes them.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum BadPixelPolicy {
    /// Refuse the probe (commands that light with it).
    Refuse,
    /// Keep them for a report to count (`probe info`).
    Keep,
}

/// The read options every input image shares.
pub fn read_options(images: &ImageInput) -> ReadOptions {
    ReadOptions { max_pixels: images.max_pixels, ..ReadOptions::default() }
}

/// Reads the probe the arguments name, checks its pixels, and places it in the world.
pub fn probe(
    file: &Path,
    args: &ProbeInput,
    images: &ImageInput,
    policy: BadPixelPolicy,
) -> Result<LoadedProbe> {
    let options = ReadOptions {
        chromaticities: match args.chromaticities {
            ChromaticitiesArg::Keep => ChromaticityPolicy::Keep,
            ChromaticitiesArg::Convert => ChromaticityPolicy::ConvertToRec709,
        },
        ..read_options(images)
    };
    let asked = args.mapping.map(Mapping::from);
    let (mut loaded, files) = if asked == Some(Mapping::CubeFaces) {
        io::read_cube_faces(file, &options)?
    } else {
        (io::read_image(file, &options)?, vec![file.to_path_buf()])
    };
    if let Some(c) = args.ball_crop {
        let cropped = loaded.image.crop(c.x, c.y, c.w, c.h);
        loaded.image = cropped.map_err(|e| e.about(format!("{}: --ball-crop", file.display())))?;
    }
    let mapping = match asked.or(loaded.envmap) {
        Some(m) => m,
        None => Mapping::detect(loaded.image.width(), loaded.image.height())
            .map_err(|e| e.about(file.display()))?,
    };
    let bad = loaded.image.bad_pixels();
    let sanitized = if images.sanitize {
        loaded.image.sanitize()
    } else {
        if policy == BadPixelPolicy::Refuse {
            loaded.image.check_radiance(&file.display().to_string())?;
        }
        0
    };
    if args.probe_scale != 1.0 {
        loaded.image.scale([args.probe_scale; 3]);
    }
    let Loaded { image, format, chromaticities, warnings, .. } = loaded;
    let probe = Probe::new(image, mapping, probe_rotation(args)).map_err(|e| e.about(file.display()))?;
    Ok(LoadedProbe { probe, format, chromaticities, warnings, bad, sanitized, files })
}

/// The rotation from the probe's file to the world: its lat-long convention, then `--yaw`,
/// then `--probe-rotate`.
fn probe_rotation(args: &ProbeInput) -> Rotation {
    let rotation = Rotation::yaw_degrees(args.yaw).after(LatLongConvention::from(args.convention).rotation());
    match args.probe_rotate {
        Some(r) => Rotation::euler_xyz_degrees(r.x, r.y, r.z).after(rotation),
        None => rotation,
    }
}

/// The warnings of reading a probe, for the report and stderr.
pub fn probe_warnings(input: &LoadedProbe) -> Vec<String> {
    let mut out: Vec<String> =
        input.warnings.iter().map(|w| format!("{}: {w}", input.files[0].display())).collect();
    if input.chromaticities.is_some_and(|c| !c.is_rec709()) {
        out.push("--chromaticities convert converts the probe to Rec.709".into());
    }
    if input.sanitized > 0 {
        out.push(format!("--sanitize set {} NaN, Inf or negative pixels to 0", input.sanitized));
    }
    out
}

/// A texture read for the solve, in probe units.
pub struct Texture {
    /// Linear radiance.
    pub image: HdrImage,
    /// Per pixel, whether an LDR channel sat at its maximum.
    pub clipped: Option<Vec<bool>>,
}

/// Reads a texture: HDR formats as linear, LDR ones sRGB-decoded with their clipped pixels,
/// times `gain`. NaN and Inf are an error naming the file unless `--sanitize` zeroes them.
pub fn texture(path: &Path, images: &ImageInput, gain: f32) -> Result<Texture> {
    let mut loaded = io::read_image(path, &read_options(images))?;
    if images.sanitize {
        for p in loaded.image.pixels_mut() {
            *p = p.map(|c| if c.is_finite() { c } else { 0.0 });
        }
    } else {
        loaded.image.check_finite(&path.display().to_string())?;
    }
    let clipped = (!loaded.format.is_hdr())
        .then(|| loaded.image.pixels().iter().map(|p| p.iter().any(|c| *c >= 1.0)).collect());
    if gain != 1.0 {
        loaded.image.scale([gain; 3]);
        loaded.image.check_finite(&path.display().to_string())?;
    }
    Ok(Texture { image: loaded.image, clipped })
}

/// Reads a texture that must be `size`, naming `role` ("emission", "albedo") when it is not.
pub fn texture_of_size(
    path: &Path,
    images: &ImageInput,
    gain: f32,
    size: (usize, usize),
    role: &str,
) -> Result<Texture> {
    let t = texture(path, images, gain)?;
    let got = (t.image.width(), t.image.height());
    if got != size {
        bail!(
            "{}: the {role} is {}x{} but the texture is {}x{}",
            path.display(),
            got.0,
            got.1,
            size.0,
            size.1
        );
    }
    Ok(t)
}

/// A mask image the texture's `size`: white (luminance above ½) where it holds.
pub fn mask(path: &Path, images: &ImageInput, size: (usize, usize)) -> Result<Vec<bool>> {
    let image = io::read_image(path, &read_options(images))?.image;
    if (image.width(), image.height()) != size {
        bail!(
            "{}: the mask is {}x{} but the texture is {}x{}",
            path.display(),
            image.width(),
            image.height(),
            size.0,
            size.1
        );
    }
    Ok(image.pixels().iter().map(|p| luminance(*p) > 0.5).collect())
}

/// Loads the mesh the arguments name.
pub fn mesh(path: &Path, input: &MeshInput) -> Result<Mesh> {
    let options = LoadOptions {
        object: input.object.clone(),
        uv_set: input.uv_set,
        normals: match input.normals {
            NormalsArg::Auto => NormalSource::Auto,
            NormalsArg::File => NormalSource::File,
            NormalsArg::Smooth => NormalSource::Smooth,
            NormalsArg::Flat => NormalSource::Flat,
        },
        max_triangles: input.max_triangles,
    };
    Ok(relume_raster::load(path, &options)?)
}

/// The mesh's warnings, naming its file.
pub fn mesh_warnings(mesh: &Mesh, path: &Path) -> Vec<String> {
    mesh.warnings.iter().map(|w| format!("{}: {w}", path.display())).collect()
}

/// Rasterises with the arguments' options at `size` with `gutter` texels; errors name the mesh.
pub fn raster(
    mesh: &Mesh,
    path: &Path,
    input: &MeshInput,
    size: (usize, usize),
    gutter: usize,
) -> Result<UvRaster> {
    let options = RasterOptions {
        uv_range: if input.uv_wrap { UvRange::Wrap } else { UvRange::Reject },
        gutter,
        ..RasterOptions::new(size.0, size.1)
    };
    Ok(relume_raster::rasterize(mesh, &options).map_err(|e| e.about(path.display()))?)
}
