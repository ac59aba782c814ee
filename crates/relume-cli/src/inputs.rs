//! Reading what commands take: probes, meshes, textures and masks, each with its file's name
//! on every error, and rasterising the mesh at the texture's size.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use relume_probe::io::{self, ChromaticityPolicy, Loaded, ReadOptions};
use relume_probe::{BadPixels, HdrImage, LatLongConvention, Mapping, Probe, Rotation, luminance};
use relume_raster::{
    BaseColor, LoadOptions, Mesh, NormalSource, Positions, RasterOptions, UvRange, UvRaster,
};

use crate::args::{
    ChromaticitiesArg, ImageInput, MeshInput, NegativesArg, NormalsArg, Page, PageFaces, ProbeInput,
};
use crate::values::{ClipLevel, Crop};

/// A probe read from the command line, with what the file said about itself.
pub struct LoadedProbe {
    /// The probe, rotated and scaled into the world.
    pub probe: Probe,
    /// The file's format.
    pub format: io::Format,
    /// The primaries the file declares.
    pub chromaticities: Option<relume_probe::color::Chromaticities>,
    /// The lat-long convention it was read in: `--convention`, the file's record, or OpenEXR's.
    pub convention: LatLongConvention,
    /// What the reader noticed.
    pub warnings: Vec<String>,
    /// NaN, Inf and negative pixels as read, before any sanitising.
    pub bad: BadPixels,
    /// The probe's negative light, as read, and what was done with it.
    pub pixels: ProbePixels,
    /// The files read (six for cube faces).
    pub files: Vec<PathBuf>,
}

/// What a report says about a probe's pixels: its negative light as read, and what the policy
/// did with it.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ProbePixels {
    /// Valid pixels with a negative channel.
    pub negative_pixels: usize,
    /// The most negative channel value.
    pub most_negative: f64,
    /// Per channel, the power of the negative values over that of the positive ones.
    pub negative_share: [f64; 3],
    /// `keep`, `clamp` or `error`.
    pub negatives: &'static str,
    /// Channels `--negatives clamp` set to 0.
    pub clamped_channels: usize,
    /// Channels `--sanitize` set to 0.
    pub sanitized_channels: usize,
}

/// The negative share of the power past which `keep` warns: more than codec noise.
const NEGATIVE_WARN: f64 = 1e-3;
/// The share past which `keep` refuses. pmndrs' DWAB warehouse, a real capture, reaches 5.7% in
/// blue beside its lamps; a broken file (signed data read as light) is far past 10%.
const NEGATIVE_REFUSE: f64 = 0.10;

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

/// The files a probe argument names: six for a cube-faces pattern, else the one.
pub fn probe_files(file: &Path, args: &ProbeInput) -> Result<Vec<PathBuf>> {
    Ok(match asked_mapping(file, args) {
        Some(Mapping::CubeFaces) => io::cube_face_paths(file)?,
        _ => vec![file.to_path_buf()],
    })
}

/// The mapping the arguments ask for: `--mapping`, or cube faces for a path that holds
/// `{face}` and names no file itself, as `probe convert --to cube-faces` writes them.
fn asked_mapping(file: &Path, args: &ProbeInput) -> Option<Mapping> {
    let pattern = file.to_string_lossy().contains("{face}") && !file.exists();
    args.mapping.map(Mapping::from).or(pattern.then_some(Mapping::CubeFaces))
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
        layer: args.layer.clone(),
        ..read_options(images)
    };
    let asked = asked_mapping(file, args);
    let (mut loaded, files) = if asked == Some(Mapping::CubeFaces) {
        io::read_cube_faces(file, &options)?
    } else {
        (io::read_image(file, &options)?, vec![file.to_path_buf()])
    };
    if let Some(c) = args.ball_crop {
        loaded.image = ball_crop(&loaded.image, c, file)?;
    }
    let mapping = match asked.or(loaded.envmap) {
        Some(m) => m,
        None => Mapping::detect(loaded.image.width(), loaded.image.height())
            .map_err(|e| e.about(file.display()))?,
    };
    let bad = loaded.image.bad_pixels();
    let sanitized_channels = if images.sanitize { loaded.image.sanitize() } else { 0 };
    if policy == BadPixelPolicy::Refuse {
        loaded.image.check_finite(&file.display().to_string())?;
    }
    if args.probe_scale != 1.0 {
        loaded.image.scale([args.probe_scale; 3]);
        // A bright sun times a large scale can still leave f32.
        if policy == BadPixelPolicy::Refuse && loaded.image.check_finite("").is_err() {
            bail!(
                "{}: --probe-scale {:?} takes its brightest pixels past single precision's range",
                file.display(),
                args.probe_scale
            );
        }
    }
    let Loaded { image, format, chromaticities, mut warnings, convention, .. } = loaded;
    let convention = read_convention(args, convention, &mut warnings);
    let rotation = probe_rotation(args, convention);
    let mut probe = Probe::new(image, mapping, rotation).map_err(|e| e.about(file.display()))?;
    let mut pixels = negative_light(&probe, &bad, args.negatives);
    pixels.sanitized_channels = sanitized_channels;
    if policy == BadPixelPolicy::Refuse {
        probe = apply_negatives(probe, &mut pixels, file, &mut warnings)?;
    }
    Ok(LoadedProbe { probe, format, chromaticities, convention, warnings, bad, pixels, files })
}

/// The ball's square of a photo: as `--ball-crop` gives it, or found.
pub fn ball_crop(photo: &HdrImage, crop: Crop, file: &Path) -> Result<HdrImage> {
    let [x, y, w, h] = match crop {
        Crop::Rect(r) => r,
        Crop::Auto => relume_capture::find_ball(photo, &file.display().to_string())?.circle.square(),
    };
    Ok(photo.crop_fractional(x, y, w, h).map_err(|e| e.about(format!("{}: --ball-crop", file.display())))?)
}

/// The probe's negative light, as its statistics give it. The statistics are a serial pass
/// over every pixel (5 ms of a 1k probe's auto prefilter): a probe the parallel check `bad`
/// found no negative pixel in skips them.
fn negative_light(probe: &Probe, bad: &BadPixels, policy: NegativesArg) -> ProbePixels {
    let stats = (bad.negative > 0).then(|| probe.stats());
    ProbePixels {
        negative_pixels: stats.as_ref().map_or(0, |s| s.negative),
        most_negative: stats.as_ref().map_or(0.0, |s| s.most_negative),
        negative_share: stats.as_ref().map_or([0.0; 3], |s| s.negative_share),
        negatives: match policy {
            NegativesArg::Keep => "keep",
            NegativesArg::Clamp => "clamp",
            NegativesArg::Error => "error",
        },
        ..ProbePixels::default()
    }
}

/// `--negatives`: keep them (warned past 0.1% of the power, refused past 5%), clamp them, or
/// refuse any.
fn apply_negatives(
    probe: Probe,
    pixels: &mut ProbePixels,
    file: &Path,
    warnings: &mut Vec<String>,
) -> Result<Probe> {
    if pixels.negative_pixels == 0 {
        return Ok(probe);
    }
    let share = pixels.negative_share.iter().fold(0.0f64, |m, v| m.max(*v));
    let percent = 100.0 * share;
    let what = file.display();
    match pixels.negatives {
        "clamp" => {
            let (mapping, rotation) = (probe.mapping(), probe.world_from_probe());
            let mut image = probe.into_image();
            pixels.clamped_channels = image.clamp_negative();
            return Ok(Probe::new(image, mapping, rotation)?);
        }
        "error" => bail!(
            "{what}: {} negative pixels (the most negative {:.4e}, {percent:.3}% of the power); --negatives keep integrates them as they are",
            pixels.negative_pixels,
            pixels.most_negative
        ),
        _ if share > NEGATIVE_REFUSE => bail!(
            "{what}: negative pixels hold {percent:.1}% of the probe's power, more than any capture or lossy codec leaves: the file is probably broken (--negatives clamp sets them to 0)"
        ),
        _ if share > NEGATIVE_WARN => warnings.push(format!(
            "{} negative pixels hold {percent:.2}% of the power (the most negative {:.4e}); they are kept in every integral (--negatives clamp sets them to 0)",
            pixels.negative_pixels, pixels.most_negative
        )),
        _ => {}
    }
    Ok(probe)
}

/// The convention a probe is read in: `--convention`, else the one its file records, else
/// OpenEXR's. A typed one that the file contradicts is read as typed, and said.
fn read_convention(
    args: &ProbeInput,
    recorded: Option<LatLongConvention>,
    warnings: &mut Vec<String>,
) -> LatLongConvention {
    let typed = args.convention.map(LatLongConvention::from);
    if let (Some(t), Some(r)) = (typed, recorded)
        && t != r
    {
        warnings.push(format!(
            "read in the {} convention, as --convention says, though relume wrote it in the {} convention (its relumeConvention attribute)",
            t.name(),
            r.name()
        ));
    }
    typed.or(recorded).unwrap_or_default()
}

/// The rotation from the probe's file to the world: its lat-long convention, then `--yaw`,
/// then `--probe-rotate`.
fn probe_rotation(args: &ProbeInput, convention: LatLongConvention) -> Rotation {
    let rotation = Rotation::yaw_degrees(args.yaw).after(convention.rotation());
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
    if input.pixels.sanitized_channels > 0 {
        out.push(format!(
            "--sanitize set {} NaN, Inf or negative channels to 0",
            input.pixels.sanitized_channels
        ));
    }
    if input.pixels.clamped_channels > 0 {
        out.push(format!("--negatives clamp set {} negative channels to 0", input.pixels.clamped_channels));
    }
    out
}

/// An albedo is at most 1, and delight's noise puts texels a little past it: up to 1.28 on
/// Spot from Mitsuba's bake, whose texture is near white in places. Past this, a texel is not
/// an albedo's.
pub const NOT_AN_ALBEDO: f32 = 1.5;

/// An albedo given to relight or render with more than 0.1% of its texels past
/// [`NOT_AN_ALBEDO`]: a radiance or a probe given as the albedo relights as a surface brighter
/// than its light, so say so.
pub fn albedo_warnings(albedo: &HdrImage, path: &Path) -> Vec<String> {
    let pixels = albedo.pixels();
    let above = pixels.iter().filter(|p| p.iter().any(|&c| c > NOT_AN_ALBEDO)).count();
    if above * 1000 <= pixels.len() {
        return Vec::new();
    }
    let brightest = pixels.iter().flatten().fold(0.0f32, |m, &c| m.max(c));
    vec![format!(
        "{}: {above} texels ({:.1}%) are above {NOT_AN_ALBEDO} and the brightest is {brightest:.3}, where an albedo is at most 1: no passive surface reflects more than it receives, so this is probably not a diffuse map from `relume delight`",
        path.display(),
        100.0 * above as f64 / pixels.len() as f64,
    )]
}

/// A texture read for the solve, in probe units.
pub struct Texture {
    /// Linear radiance.
    pub image: HdrImage,
    /// Per pixel, whether an LDR channel sat at its maximum.
    pub clipped: Option<Vec<bool>>,
    /// Whether it was read from an HDR format, whose values no code clips.
    pub hdr: bool,
}

/// Reads a texture: HDR formats as linear, LDR ones sRGB-decoded, and a .glb/.gltf's base
/// colour (its texture times its factor), of the primitives `mesh` picks; times `gain`. NaN
/// and Inf are an error naming the file unless `--sanitize` zeroes them. LDR texels with a
/// channel at or above `clip` are marked clipped.
pub fn texture(
    path: &Path,
    (images, mesh): (&ImageInput, &LoadOptions),
    gain: f32,
    clip: ClipLevel,
) -> Result<Texture> {
    let options = read_options(images);
    let (mut loaded, factor) = match relume_raster::base_color(path, mesh)? {
        Some(BaseColor { image: Some((bytes, _mime)), factor }) => {
            (io::decode_image(&bytes, &embedded_name(path), &options)?, factor)
        }
        Some(BaseColor { image: None, factor }) => bail!(
            "{}: its primitives have no base-colour texture{}; give the texture as an image file",
            path.display(),
            if factor == [1.0; 3] {
                String::new()
            } else {
                format!(", only a factor ({}, {}, {})", factor[0], factor[1], factor[2])
            }
        ),
        None if mesh_format(path) == Some(MeshFormat::Obj) => {
            bail!("{}: is a mesh, not an image; give its texture (its .mtl's map_Kd)", path.display())
        }
        None => (io::read_image(path, &options)?, [1.0; 3]),
    };
    if images.sanitize {
        loaded.image.sanitize();
    } else {
        loaded.image.check_finite(&path.display().to_string())?;
    }
    // An LDR code c decodes to srgb_to_linear(c/255): compare in linear, a hair under the code.
    let clipped = match clip.0.filter(|_| !loaded.format.is_hdr()) {
        Some(code) => {
            let level = relume_probe::color::srgb_to_linear((code as f32 - 0.5) / 255.0);
            Some(loaded.image.pixels().iter().map(|p| p.iter().any(|c| *c >= level)).collect())
        }
        None => None,
    };
    // A glTF's factor tints its texture's linear values (glTF 2.0, 3.9.2); the clipped codes
    // are the image's own.
    let gain = factor.map(|f| f * gain);
    if gain != [1.0; 3] {
        loaded.image.scale(gain);
        loaded.image.check_finite(&path.display().to_string())?;
    }
    Ok(Texture { image: loaded.image, clipped, hdr: loaded.format.is_hdr() })
}

/// The base-colour image a glTF carries, as messages name it.
pub fn embedded_name(path: &Path) -> String {
    format!("{} (its base-colour texture)", path.display())
}

/// A mesh file's format, as its extension names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront .obj.
    Obj,
    /// .gltf or .glb.
    Gltf,
}

/// The mesh format `path`'s extension names, if any.
pub fn mesh_format(path: &Path) -> Option<MeshFormat> {
    match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
        "obj" => Some(MeshFormat::Obj),
        "gltf" | "glb" => Some(MeshFormat::Gltf),
        _ => None,
    }
}

/// Reads a texture that must be `size`, naming `role` ("emission", "albedo") when it is not.
pub fn texture_of_size(
    path: &Path,
    images: &ImageInput,
    gain: f32,
    size: (usize, usize),
    role: &str,
) -> Result<Texture> {
    let t = texture(path, (images, &LoadOptions::default()), gain, ClipLevel(None))?;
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

/// A texture page: the flags that read its faces, and its texture.
#[derive(Clone, Debug, PartialEq)]
pub struct PageInput {
    pub input: MeshInput,
    pub path: PathBuf,
}

/// One page as an atlas takes it: the flags that read its faces, the faces, and its texture's
/// size.
pub type AtlasPage<'a> = (&'a MeshInput, &'a Mesh, (usize, usize));

/// The atlas of several `pages` of `path`, `gap` texels apart, or why there is none, naming the
/// page: one whose UV island is wider than its texture, or `input`'s `--uv-outside clip`,
/// which keeps each page to its own [0, 1] where an atlas wraps them. `--uv-outside error`,
/// which refuses UVs outside [0, 1], is an error here, naming the page.
pub fn atlas(
    path: &Path,
    input: &MeshInput,
    pages: &[AtlasPage],
    gap: usize,
) -> Result<std::result::Result<relume_raster::Atlas, String>> {
    let outside = |m: &Mesh| m.uvs.iter().any(|uv| uv.min_element() < 0.0 || uv.max_element() > 1.0);
    match input.uv_outside {
        crate::args::UvOutsideArg::Wrap => {}
        crate::args::UvOutsideArg::Clip => {
            return Ok(Err(
                "--uv-outside clip keeps each page to its own [0, 1], and one atlas wraps them".into()
            ));
        }
        crate::args::UvOutsideArg::Error => {
            if let Some((page, _, _)) = pages.iter().find(|(_, mesh, _)| outside(mesh)) {
                bail!(
                    "{}: the UVs of page {} leave [0, 1] (--uv-outside error)",
                    path.display(),
                    page.page_name()
                );
            }
        }
    }
    let sized: Vec<(&Mesh, (usize, usize))> = pages.iter().map(|(_, mesh, size)| (*mesh, *size)).collect();
    Ok(relume_raster::Atlas::new(&sized, gap).map_err(|e| {
        // The page that makes no atlas even alone.
        let alone =
            pages.iter().find(|(_, mesh, size)| relume_raster::Atlas::new(&[(*mesh, *size)], 0).is_err());
        match (e.kind(), alone) {
            (relume_probe::ErrorKind::NotSupported, Some((page, _, _))) => format!(
                "a UV island of page {} is wider than its texture, which one atlas cannot repeat",
                page.page_name()
            ),
            _ => e.to_string(),
        }
    }))
}

/// The texture pages of a run: one per `--page` (`given`); else `texture`, the one texture of
/// the faces `input` reads from `mesh`, which for a glTF's own base colour (`texture` is the
/// mesh) is one page per material where each of its materials has a name and a texture of its
/// own, as `relume asset` and photogrammetry exports write them; none without a texture.
pub fn pages(
    mesh: &Path,
    input: &MeshInput,
    given: &[Page],
    texture: Option<&Path>,
) -> Result<Vec<PageInput>> {
    if !given.is_empty() {
        let page = |p: &Page| PageInput { input: input.page(&p.faces), path: p.file.clone() };
        return Ok(given.iter().map(page).collect());
    }
    let Some(texture) = texture else { return Ok(Vec::new()) };
    let one = vec![PageInput { input: input.clone(), path: texture.to_path_buf() }];
    if texture != mesh || !input.part_flags().is_empty() {
        return Ok(one);
    }
    let materials = relume_raster::gltf_materials(mesh, &load_options(input))?;
    let mut names: Vec<&str> =
        materials.iter().filter(|m| m.textured).filter_map(|m| m.name.as_deref()).collect();
    names.sort_unstable();
    names.dedup();
    if materials.len() < 2 || names.len() < materials.len() {
        return Ok(one);
    }
    let page = |m: &relume_raster::MaterialUse| PageInput {
        input: input.page(&PageFaces::Material(m.name.clone().unwrap_or_default())),
        path: mesh.to_path_buf(),
    };
    Ok(materials.iter().map(page).collect())
}

/// Loads the mesh the arguments name.
pub fn mesh(path: &Path, input: &MeshInput) -> Result<Mesh> {
    Ok(relume_raster::load(path, &load_options(input))?)
}

/// The mesh flags as the loader takes them.
pub fn load_options(input: &MeshInput) -> LoadOptions {
    LoadOptions {
        object: input.object.clone(),
        material: input.material.clone(),
        udim: input.udim,
        uv_set: input.uv_set,
        normals: match input.normals {
            NormalsArg::Auto => NormalSource::Auto,
            NormalsArg::File => NormalSource::File,
            NormalsArg::Smooth => NormalSource::Smooth,
            NormalsArg::Flat => NormalSource::Flat,
        },
        max_triangles: input.max_triangles,
    }
}

/// The mesh's warnings, naming its file.
pub fn mesh_warnings(mesh: &Mesh, path: &Path) -> Vec<String> {
    let mut warnings: Vec<String> =
        mesh.warnings.iter().map(|w| format!("{}: {w}", path.display())).collect();
    warnings.extend(texture_pages_warning(&mesh.texture_pages, path));
    warnings.extend(udim_warning(mesh, path));
    warnings
}

/// A layout whose islands sit in several UDIM tiles, each tile's texture its own: one texture
/// read for all of them overlays the tiles. A texture repeated across faces spreads over tiles
/// too, but its triangles cross the tiles' edges; past 1% of them crossing, it is not UDIM.
/// Nor is a tile that holds under 1% of the triangles, as UVs a little outside [0, 1] leave.
fn udim_warning(mesh: &Mesh, path: &Path) -> Option<String> {
    let layout = relume_raster::udim_layout(mesh);
    let share = |n: usize| n * 100 >= mesh.triangles.len();
    let tiles: Vec<String> =
        layout.tiles.iter().filter(|(_, n)| share(*n)).map(|(t, _)| t.to_string()).collect();
    if tiles.len() < 2 || layout.crossing * 100 > mesh.triangles.len() {
        return None;
    }
    Some(format!(
        "{}: its UVs lie in {} UDIM tiles ({}), and relume reads one texture for all of them; --udim {} picks one tile's faces",
        path.display(),
        tiles.len(),
        tiles.join(", "),
        tiles[0]
    ))
}

/// Faces whose materials name several textures, with the flag that picks one material's.
fn texture_pages_warning(pages: &[(String, String)], path: &Path) -> Option<String> {
    let first = pages.first()?;
    let named: Vec<String> = pages.iter().map(|(material, map)| format!("{material}: {map}")).collect();
    let mut maps: Vec<&String> = pages.iter().map(|(_, map)| map).collect();
    maps.sort_unstable();
    maps.dedup();
    Some(format!(
        "{}: its materials name {} textures ({}), and relume reads one for all its faces: those of the other materials read texels laid out for another image; --material {} picks one material's faces",
        path.display(),
        maps.len(),
        named.join(", "),
        first.0
    ))
}

/// Rasterises with the arguments' options at `size` with `gutter` texels; errors name the mesh.
pub fn raster(
    mesh: &Mesh,
    path: &Path,
    input: &MeshInput,
    size: (usize, usize),
    (gutter, positions): (usize, Positions),
) -> Result<UvRaster> {
    let options = RasterOptions {
        uv_range: if input.uv_wrap { UvRange::Wrap } else { input.uv_outside.into() },
        gutter,
        positions,
        ..RasterOptions::new(size.0, size.1)
    };
    Ok(relume_raster::rasterize(mesh, &options).map_err(|e| e.about(path.display()))?)
}

/// What the raster's counts say a user should know: triangles across the texture's border.
pub fn raster_warnings(raster: &UvRaster, input: &MeshInput) -> Vec<String> {
    let n = raster.stats.triangles_crossing_border;
    if n == 0 {
        return Vec::new();
    }
    let how = match UvRange::from(input.uv_outside) {
        UvRange::Wrap => {
            "the UVs wrap, as OBJ and glTF repeat textures (--uv-outside clip keeps [0, 1] only)"
        }
        UvRange::Clip => "only the parts inside [0, 1] are kept",
        UvRange::Reject => "refused",
    };
    let crossing = if n == 1 { "1 triangle crosses" } else { &format!("{n} triangles cross") };
    vec![format!("{crossing} the texture's border; {how}")]
}
