//! `relume render`: camera views of the mesh under a new probe, relit or with its raw texture.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use glam::Vec3;
use relume_probe::io::{self, WriteOptions};
use relume_probe::{Direction, HdrImage, Probe, color};
use relume_raster::{Mesh, Positions, UvRaster};
use relume_render::{Camera, Film, MipMap, Part, RenderOptions, Surface};
use serde::Serialize;

use crate::args::{MeshInput, RenderArgs, VisibilityArg};
use crate::inputs::{self, BadPixelPolicy, LoadedProbe, PageInput, ProbePixels};
use crate::lighting::{self, MESH_VALIDATION, Selection};
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::preview;
use crate::report::{MethodReport, Normals, show_warnings};
use crate::stages::{Stages, Timings};
use crate::values::Background;
use crate::values::ClipLevel;
use crate::visibility::{self, InterreflectionReport, VisibilityReport};

/// One page as read: its diffuse map, and its faces where they are not the whole mesh.
struct PageRead {
    page: PageInput,
    part: Option<Mesh>,
    albedo: HdrImage,
}

impl PageRead {
    /// The page's faces, out of the `whole` mesh read.
    fn mesh<'a>(&'a self, whole: &'a Mesh) -> &'a Mesh {
        self.part.as_ref().unwrap_or(whole)
    }
}

/// Everything `render` reads.
struct Inputs {
    mesh: Mesh,
    pages: Vec<PageRead>,
    texture: Option<HdrImage>,
    probe: LoadedProbe,
}

fn read_inputs(args: &RenderArgs, pages: &[PageInput]) -> Result<Inputs> {
    let mesh = inputs::mesh(&args.mesh, &args.mesh_input)?;
    let read = |p: &Path, input: &MeshInput| {
        inputs::texture(p, (&args.images, &inputs::load_options(input)), 1.0, ClipLevel(None))
            .map(|t| t.image)
    };
    let mut read_pages = Vec::new();
    for page in pages {
        let part =
            (page.input != args.mesh_input).then(|| inputs::mesh(&args.mesh, &page.input)).transpose()?;
        let albedo = read(&page.path, &page.input)?;
        read_pages.push(PageRead { page: page.clone(), part, albedo });
    }
    let texture = args.texture.as_deref().map(|p| read(p, &args.mesh_input)).transpose()?;
    if let (Some(t), [page]) = (&texture, read_pages.as_slice()) {
        let a = &page.albedo;
        if (a.width(), a.height()) != (t.width(), t.height()) {
            bail!(
                "{}: the albedo is {}x{} but the texture it is compared with is {}x{}; they must share one UV layout",
                page.page.path.display(),
                a.width(),
                a.height(),
                t.width(),
                t.height()
            );
        }
    }
    let l = &args.lighting;
    let probe = inputs::probe(&l.probe, &l.probe_input, &args.images, BadPixelPolicy::Refuse)?;
    Ok(Inputs { mesh, pages: read_pages, texture, probe })
}

/// The mesh's bounding box.
fn bounds(mesh: &Mesh) -> (Vec3, Vec3) {
    mesh.positions.iter().fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| {
        (lo.min(*p), hi.max(*p))
    })
}

/// The side the default camera looks from: glTF's +Z, which that format names the front, or
/// for other meshes the horizontal axis along which the mesh shows the most area.
fn front(args: &RenderArgs, mesh: &Mesh, up: Direction) -> Direction {
    match inputs::mesh_format(&args.mesh) {
        // glTF's front, unless the up the user gave leaves it no side to be seen from.
        Some(inputs::MeshFormat::Gltf) if Direction::Z.dot(up).abs() < 0.9 => Direction::Z,
        _ => relume_render::front_of(mesh, up),
    }
}

/// The camera the arguments describe, or one that frames the box `[min, max]` from the front
/// of `mesh`, rising along `--up`.
fn camera(args: &RenderArgs, (min, max): (Vec3, Vec3), mesh: &Mesh, aspect: f32) -> Result<Camera> {
    let c = &args.camera;
    let centre = (min + max) * 0.5;
    let Some(up) = Direction::new(c.up) else { bail!("--up {}: the up direction cannot be zero", c.up) };
    Ok(match c.eye {
        Some(eye) => Camera::look_at(eye, c.target.unwrap_or(centre), c.up, c.fov)?,
        None => {
            let aim = relume_render::Aim { front: front(args, mesh, up), up };
            let framed = Camera::framing_from(min, max, c.fov, aspect, aim)?;
            match c.target {
                // Keep the framing's distance and direction, aimed at the given target.
                Some(t) => Camera::look_at(framed.eye() + t - centre, t, c.up, c.fov)?,
                None => framed,
            }
        }
    })
}

/// What the probe, the method, the mesh, the albedo and the shadows say a user should know.
fn render_warnings(
    args: &RenderArgs,
    inputs: &Inputs,
    selection: Option<&Selection>,
    passes: &Passes,
) -> Vec<String> {
    let mut warnings = inputs::probe_warnings(&inputs.probe);
    if selection.is_some() {
        warnings.extend(lighting::unused_settings(&args.lighting.method, &[]));
        warnings.extend(visibility::bounces_unused(args.visibility.visibility, &args.bounces));
    } else {
        warnings.extend(unused_by_raw_texture(args));
    }
    warnings.extend(selection.iter().flat_map(|s| s.warnings.iter().cloned()));
    let images: Vec<&Path> = std::iter::once(args.output.as_path()).chain(args.exr.as_deref()).collect();
    warnings.extend(crate::outputs::unused_output_flags(&images, Some(&args.preview), args.pixel_type));
    // A page's faces say what the file says, less the advice to pick one page.
    let faces = inputs.pages.first().map_or(&inputs.mesh, |page| page.mesh(&inputs.mesh));
    warnings.extend(inputs::mesh_warnings(faces, &args.mesh));
    warnings.extend(unpaged(inputs));
    for page in &inputs.pages {
        warnings.extend(inputs::albedo_warnings(&page.albedo, &page.page.path));
    }
    // Pages are parts the user did not pick: what lies between them is said once, below.
    let input = match inputs.pages.as_slice() {
        [one] if args.page.is_empty() => &one.page.input,
        _ => &args.mesh_input,
    };
    for warning in passes.visibility.iter().flatten().flat_map(|v| visibility::warnings(v, input)) {
        if !warnings.contains(&warning) {
            warnings.push(warning);
        }
    }
    if !args.page.is_empty() || inputs.pages.len() > 1 {
        warnings.extend(between_pages(passes));
    }
    warnings
}

/// A warning naming the method's and the visibility pass's flags typed for a view of the
/// captured texture alone, which shows it as it is: no method and no pass runs.
fn unused_by_raw_texture(args: &RenderArgs) -> Option<String> {
    let method = &args.lighting.method;
    let mut typed: Vec<String> = method.choice_given.iter().map(|f| f.to_string()).collect();
    typed.extend(method.given.iter().map(|s| format!("--{}", s.id())));
    typed.extend(args.visibility.typed.then(|| "--visibility".to_string()));
    typed.extend(args.bounces.bounces.map(|_| "--bounces".to_string()));
    let flags = crate::report::flags_are(&typed)?;
    Some(format!(
        "{flags} not used: without --albedo the view shows --texture as captured, and no irradiance is computed"
    ))
}

/// What the film is: its size, samples and background.
fn render_options(args: &RenderArgs, (width, height): (usize, usize)) -> RenderOptions {
    let background = match args.camera.background {
        Background::Probe => relume_render::Background::Probe,
        Background::Color(c) => relume_render::Background::Color(c),
    };
    RenderOptions { width, height, spp: args.camera.spp, background }
}

/// Where pages were traced apart, the gather rays that met another page's faces: each page's
/// bounces are solved in its own texture, which holds no other page's light.
fn between_pages(passes: &Passes) -> Option<String> {
    let hits: u64 = passes.interreflection.iter().flatten().map(|r| r.outside_part_hits).sum();
    (hits > 0).then(|| {
        let why = passes.apart.as_ref().map_or(String::new(), |why| format!(" ({why}, so the pages make no atlas)"));
        format!(
            "light bounces within each page but not between pages{why}: {hits} gather rays met faces of another page, or of none, and read no light there"
        )
    })
}

/// A warning where the pages leave triangles out: they are not drawn.
fn unpaged(inputs: &Inputs) -> Option<String> {
    if inputs.pages.iter().all(|p| p.part.is_none()) {
        return None;
    }
    let paged: usize = inputs.pages.iter().map(|p| p.mesh(&inputs.mesh).triangles.len()).sum();
    let all = inputs.mesh.triangles.len();
    (paged < all).then(|| {
        let left = crate::report::counted(all - paged, "triangle");
        format!("{left} of {all} lie in no page given and are not drawn")
    })
}

/// The relit lighting, when there is an albedo to relight: validated on the mesh's normals.
fn select(args: &RenderArgs, inputs: &Inputs, (w, h): (usize, usize)) -> Result<Option<Selection>> {
    if inputs.pages.is_empty() {
        return Ok(None);
    }
    let normals: Vec<Direction> = inputs.mesh.normals.iter().filter_map(|n| Direction::new(*n)).collect();
    let validation = lighting::spread(normals, MESH_VALIDATION);
    if validation.is_empty() {
        bail!("{}: the mesh has no usable normals", args.mesh.display());
    }
    let expected = w * h * args.camera.spp / 3;
    let probe = &inputs.probe.probe;
    Ok(Some(lighting::select(probe, &args.lighting.method, &validation, Normals::Mesh, expected)?))
}

/// The shadows and the light the mesh throws on itself, for every page.
struct Passes {
    /// Per page, its relit texture carrying them, where any of its texels is shaded.
    shadowed: Vec<Option<HdrImage>>,
    /// What the passes report: one for the whole mesh where every page was traced at once
    /// (`joint`), else one per page.
    visibility: Vec<Option<VisibilityReport>>,
    interreflection: Vec<Option<InterreflectionReport>>,
    joint: bool,
    /// Where several pages were traced apart, why.
    apart: Option<String>,
}

/// The passes over the pages, with `--visibility`. Several pages are traced at once in an
/// atlas of them all, so that light bounces from page to page; where they make no atlas, each
/// is traced apart, shaded by the whole mesh, and says why.
fn passes(args: &RenderArgs, inputs: &Inputs, selection: Option<&Selection>) -> Result<Passes> {
    let n = inputs.pages.len();
    let mut passes = Passes {
        shadowed: vec![None; n],
        visibility: Vec::new(),
        interreflection: Vec::new(),
        joint: false,
        apart: None,
    };
    // Without visibility the albedo's raster is not needed at all.
    let Some(selection) = selection.filter(|_| args.visibility.visibility != VisibilityArg::Off) else {
        return Ok(passes);
    };
    if n > 1 {
        let sized: Vec<inputs::AtlasPage> = inputs
            .pages
            .iter()
            .map(|p| (&p.page.input, p.mesh(&inputs.mesh), (p.albedo.width(), p.albedo.height())))
            .collect();
        let atlas = inputs::atlas(&args.mesh, &args.mesh_input, &sized, 2 * RELIT_GUTTER)?;
        match atlas {
            Ok(atlas) => {
                let albedos: Vec<&HdrImage> = inputs.pages.iter().map(|p| &p.albedo).collect();
                let albedo = atlas.assemble(&albedos)?;
                let raster = page_raster(args, (&atlas.mesh, &albedo, &args.mesh_input))?;
                let widest = atlas.places.iter().map(|p| p.width).max().unwrap_or(atlas.width);
                let faces = (&atlas.mesh, &raster, &albedo, &args.mesh_input, widest);
                let (texture, visibility, bounced) =
                    split(shadowed(args, &inputs.probe.probe, faces, selection)?);
                if let Some(texture) = texture {
                    let covered: Vec<bool> =
                        (0..atlas.width * atlas.height).map(|i| raster.is_covered(i)).collect();
                    let cut = |k| atlas.cut(&texture, &covered, k).map(Some);
                    passes.shadowed = (0..n).map(cut).collect::<Result<_, _>>()?;
                }
                (passes.visibility, passes.interreflection, passes.joint) =
                    (vec![visibility], vec![bounced], true);
                return Ok(passes);
            }
            Err(why) => passes.apart = Some(why),
        }
    }
    for (k, page) in inputs.pages.iter().enumerate() {
        let (mesh, albedo) = (page.mesh(&inputs.mesh), &page.albedo);
        let raster = page_raster(args, (mesh, albedo, &page.page.input))?;
        let faces = (mesh, &raster, albedo, &page.page.input, raster.width);
        let (texture, visibility, bounced) = split(shadowed(args, &inputs.probe.probe, faces, selection)?);
        passes.shadowed[k] = texture;
        passes.visibility.push(visibility);
        passes.interreflection.push(bounced);
    }
    Ok(passes)
}

/// A pass's relit texture and reports, each where there is one.
fn split(
    shaded: Option<Shaded>,
) -> (Option<HdrImage>, Option<VisibilityReport>, Option<InterreflectionReport>) {
    match shaded {
        Some((texture, visibility, bounced)) => (texture, Some(visibility), bounced),
        None => (None, None, None),
    }
}

/// The raster, with positions, of the faces `mesh` (read with `input`) at `albedo`'s size.
fn page_raster(args: &RenderArgs, (mesh, albedo, input): (&Mesh, &HdrImage, &MeshInput)) -> Result<UvRaster> {
    let size = (albedo.width(), albedo.height());
    inputs::raster(mesh, &args.mesh, input, size, (0, Positions::Keep))
}

/// The shadows of the mesh under the probe on the faces `mesh`, read from `--mesh` with
/// `input`, rasterised in `raster` and textured by `albedo`, and the relit texture that
/// carries them when any texel is shaded (`None` keeps the per-pixel relighting, unchanged).
/// Its bounces gather as densely as in a texture `page_width` wide.
fn shadowed(
    args: &RenderArgs,
    probe: &Probe,
    (mesh, raster, albedo, input, page_width): (&Mesh, &UvRaster, &HdrImage, &MeshInput, usize),
    selection: &Selection,
) -> Result<Option<Shaded>> {
    let tolerance = args.lighting.method.tolerance;
    let vis = args.visibility.visibility;
    let Some(mut shadows) = visibility::shadows(vis, mesh, (&args.mesh, input), raster, probe, tolerance)?
    else {
        return Ok(None);
    };
    shadows.gather_stride = relume_visibility::gather_stride(page_width);
    let blocked = &shadows.visibility.blocked;
    if blocked.iter().all(|b| *b == [0.0; 3]) {
        return Ok(Some((None, shadows.report, None)));
    }
    let (relit, bounced) = visibility::relit(
        (mesh, raster),
        (albedo, None),
        (selection.irradiance.as_ref(), Some(&shadows)),
        (args.bounces.bounces(), RELIT_GUTTER),
    )?;
    if let Some(r) = &bounced {
        let of = input
            .part_flags()
            .is_empty()
            .then(String::new)
            .unwrap_or_else(|| format!(" of {}", input.page_name()));
        say!("relume: interreflection{of}: {}", r.verdict);
    }
    Ok(Some((Some(relit), shadows.report, bounced)))
}

/// The relit texture with the mesh's shadows and light on itself (`None` where no texel is
/// shaded), and what the visibility pass and the bounces report.
type Shaded = (Option<HdrImage>, VisibilityReport, Option<InterreflectionReport>);

/// Texels of gutter around the shadowed texture's islands, so that mip-mapped reads at
/// silhouettes stay on surface.
const RELIT_GUTTER: usize = 8;

/// One page of the view: its faces, its albedo, and with visibility, its relit texture with
/// the mesh's own shadows, shown as it is.
struct PageView<'a> {
    mesh: &'a Mesh,
    albedo: MipMap,
    shadowed: Option<MipMap>,
}

/// What one view shows: the relit diffuse maps, the raw texture, or both side by side.
struct Views<'a> {
    mesh: &'a Mesh,
    probe: &'a Probe,
    pages: Vec<PageView<'a>>,
    texture: Option<MipMap>,
    selection: Option<&'a Selection>,
    compare: bool,
    options: RenderOptions,
}

impl<'a> Views<'a> {
    fn new(
        args: &RenderArgs,
        inputs: &'a Inputs,
        (selection, shadowed): (Option<&'a Selection>, Vec<Option<HdrImage>>),
        (w, h): (usize, usize),
    ) -> Self {
        let page = |(page, shadowed): (&'a PageRead, Option<HdrImage>)| PageView {
            mesh: page.mesh(&inputs.mesh),
            albedo: MipMap::new(&page.albedo),
            shadowed: shadowed.as_ref().map(MipMap::new),
        };
        Views {
            mesh: &inputs.mesh,
            probe: &inputs.probe.probe,
            pages: inputs.pages.iter().zip(shadowed).map(page).collect(),
            texture: inputs.texture.as_ref().map(MipMap::new),
            selection,
            compare: args.compare,
            options: render_options(args, (w, h)),
        }
    }

    fn film(&self, camera: &Camera, parts: &[Part]) -> Result<Film> {
        Ok(relume_render::render_parts(parts, camera, self.probe, &self.options)?)
    }

    /// The pages relit: each page's shadowed texture where it has one, else its albedo under
    /// the selected irradiance.
    fn relit<'b>(&'b self, camera: &Camera, selection: &'b Selection) -> Result<HdrImage> {
        let irradiance = selection.irradiance.as_ref();
        let part = |page: &'b PageView| Part {
            mesh: page.mesh,
            surface: match &page.shadowed {
                Some(texture) => Surface::Baked { texture },
                None => Surface::Relit { albedo: &page.albedo, irradiance },
            },
        };
        let parts: Vec<Part> = self.pages.iter().map(part).collect();
        Ok(self.film(camera, &parts)?.image)
    }

    /// The view from `camera`.
    fn render(&self, camera: &Camera) -> Result<HdrImage> {
        let relit = match self.selection {
            Some(s) if !self.pages.is_empty() => Some(self.relit(camera, s)?),
            _ => None,
        };
        let baked = match &self.texture {
            Some(texture) if self.compare || relit.is_none() => Some(
                self.film(camera, &[Part { mesh: self.mesh, surface: Surface::Baked { texture } }])?.image,
            ),
            _ => None,
        };
        Ok(match (baked, relit) {
            (Some(raw), Some(lit)) => side_by_side(&raw, &lit),
            (Some(image), None) | (None, Some(image)) => image,
            (None, None) => bail!("nothing to render: give --albedo or --texture"),
        })
    }
}

/// Two images side by side, left then right.
fn side_by_side(left: &HdrImage, right: &HdrImage) -> HdrImage {
    let (w, h) = (left.width(), left.height());
    HdrImage::from_fn(2 * w, h, |x, y| if x < w { left.get(x, y) } else { right.get(x - w, y) })
}

/// The view as 8-bit sRGB RGBA, for GIF frames.
fn rgba8(image: &HdrImage, exposure: f32, tonemap: color::Tonemap) -> image::RgbaImage {
    let shown = io::preview(image, exposure, tonemap);
    let bytes: Vec<u8> = shown
        .pixels()
        .iter()
        .flat_map(|p| {
            let [r, g, b] = p.map(|c| (color::linear_to_srgb(c.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8);
            [r, g, b, 255]
        })
        .collect();
    image::RgbaImage::from_raw(image.width() as u32, image.height() as u32, bytes).unwrap_or_default()
}

/// The turntable's frame paths, `STEM_000.png …`, and its `STEM.gif`.
fn turntable_paths(args: &RenderArgs) -> (Vec<PathBuf>, PathBuf) {
    let stem = args.output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or("view".into());
    let dir = args.output.parent().map(Path::to_path_buf).unwrap_or_default();
    let n = args.turntable.unwrap_or(0) as usize;
    let frames = (0..n).map(|k| dir.join(format!("{stem}_{k:03}.png"))).collect();
    (frames, dir.join(format!("{stem}.gif")))
}

/// How the PNG previews look: one exposure for the view and every turntable frame.
struct Look {
    options: WriteOptions,
    /// The width of one `--compare` panel, to label; `None` without `--compare`.
    panel: Option<usize>,
}

impl Look {
    /// The preview of `image`: labelled panels when comparing. Labels go on previews only;
    /// the linear EXR stays a measurement.
    fn show(&self, image: &HdrImage) -> HdrImage {
        let Some(panel) = self.panel else { return image.clone() };
        let mut shown = image.clone();
        let scale = (image.height() / 160).max(1);
        // Shows white after the exposure and any tone curve.
        let ink = 4.0 / self.options.exposure.exp2();
        preview::label(&mut shown, (4 * scale, 4 * scale), "capture", scale, ink);
        preview::label(&mut shown, (panel + 4 * scale, 4 * scale), "relit", scale, ink);
        shown
    }
}

/// `n` frames orbiting the up axis through the pivot, into the planned frame paths and GIF.
fn turntable(
    (views, look): (&Views, &Look),
    camera: &Camera,
    pivot: Vec3,
    outputs: &Outputs,
    (paths, gif, stages): (&[PathBuf], &Path, &Stages),
) -> Result<()> {
    let n = paths.len();
    let mut frames = Vec::with_capacity(n);
    for (k, path) in paths.iter().enumerate() {
        stages.note(format!("turntable frame {}/{n}", k + 1));
        let frame = look.show(&views.render(&camera.orbit(pivot, 360.0 * k as f32 / n as f32)?)?);
        outputs.write_image(path, &frame, &look.options)?;
        let rgba = rgba8(&frame, look.options.exposure, look.options.tonemap);
        frames.push(image::Frame::from_parts(rgba, 0, 0, image::Delay::from_numer_denom_ms(1000, 24)));
        stages.step();
    }
    outputs.write_with(gif, |f| {
        let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(f, 10);
        encoder.set_repeat(image::codecs::gif::Repeat::Infinite)?;
        encoder.encode_frames(frames).with_context(|| format!("{}: cannot encode", gif.display()))
    })
}

/// Plans the view, its EXR, the turntable and the report.
fn plan(args: &RenderArgs, pages: &[PageInput]) -> Result<Outputs> {
    let (frames, gif) = turntable_paths(args);
    let mut planned = vec![(args.output.as_path(), Kind::Image)];
    planned.extend(args.exr.as_deref().map(|p| (p, Kind::Image)));
    planned.extend(frames.iter().map(|p| (p.as_path(), Kind::Image)));
    if args.turntable.is_some() {
        planned.push((gif.as_path(), Kind::Other));
    }
    planned.extend(args.report.report.as_deref().map(|p| (p, Kind::Other)));
    let mut inputs = vec![args.mesh.clone()];
    inputs.extend(pages.iter().map(|p| p.path.clone()).chain(args.texture.clone()));
    let l = &args.lighting;
    inputs.extend(inputs::probe_files(&l.probe, &l.probe_input)?);
    Outputs::plan(&planned, &inputs)
}

/// What rendering needs at its peak: the mesh, the textures and their mip maps, the probe and
/// its sources, the film of each panel, and the turntable's frames kept for the GIF.
fn memory_estimate(args: &RenderArgs, pages: &[PageInput]) -> Result<memory::Estimate> {
    let l = &args.lighting;
    let probe_files = inputs::probe_files(&l.probe, &l.probe_input)?;
    memory::refuse_oversized(
        pages
            .iter()
            .map(|p| p.path.as_path())
            .chain(args.texture.as_deref())
            .chain(probe_files.iter().map(PathBuf::as_path)),
        args.images.max_pixels,
    )?;
    let probe = memory::probe(&probe_files);
    let albedos: Vec<memory::TextureSize> =
        pages.iter().map(|p| memory::TextureSize::of(&p.path, &inputs::load_options(&p.input))).collect();
    let texture =
        args.texture.as_deref().map(|p| memory::TextureSize::of(p, &inputs::load_options(&args.mesh_input)));
    for t in albedos.iter().chain(&texture) {
        t.refuse_oversized(args.images.max_pixels)?;
    }
    let textures: memory::Cost = albedos.iter().chain(&texture).map(memory::TextureSize::cost).sum();
    // A mip map adds a third of its texture.
    let mips: u64 = albedos.iter().chain(&texture).map(|t| 16 * t.pixels()).sum();
    let (w, h) = args.camera.size.square_or_exact();
    let panels = if args.compare { 2 } else { 1 };
    // Each panel's film; a GIF frame keeps 4 bytes a pixel until the GIF is written.
    let per_pixel = panels * (memory::FILM_PER_PIXEL + 4 * args.turntable.unwrap_or(0) as u64);
    // Pages each read their own faces beside the whole mesh: at most the mesh again.
    let mesh = memory::MeshSize::of(&args.mesh);
    let mut meshes: memory::Cost = (0..pages.len().clamp(1, 2)).map(|_| mesh.cost()).sum();
    meshes = meshes
        + if shadows_per_texel(args) > 0 { memory::traced_against(&mesh, pages) } else { mesh.rasterising() };
    let inputs = meshes + probe + textures;
    // Several pages are traced in an atlas: their albedos assembled, the relit one cut again.
    let per_texel = shadows_per_texel(args) + if pages.len() > 1 { 24 } else { 0 };
    let shadows = if shadows_per_texel(args) > 0 {
        per_texel * memory::atlas_texels(&albedos, 2 * RELIT_GUTTER as u64)
    } else {
        0
    };
    // The textures' work does not shrink with the film.
    let kept = inputs + memory::Cost { reading: 0, held: mips + shadows };
    let limit = args.resources.limit();
    let advice = match memory::side_that_fits(limit, kept, per_pixel) {
        None if shadows > 0 => format!(
            "the albedo's shadows and light take about {} of it: --visibility off leaves them out, or resize --albedo",
            memory::Bytes(shadows)
        ),
        _ => memory::advice(limit, kept, per_pixel, |side| format!("a --size of {side} or less would fit")),
    };
    Ok(memory::Estimate::new(
        inputs,
        mips + shadows + per_pixel * (w * h) as u64,
        format!("rendering a {w}x{h} view of {}", args.mesh.display()),
        advice,
    ))
}

/// With visibility, what the albedo's texels hold: its raster, the pass, the bounces, and the
/// shadowed texture and its mip map.
fn shadows_per_texel(args: &RenderArgs) -> u64 {
    if args.visibility.visibility == VisibilityArg::Off {
        return 0;
    }
    let bounces = match args.bounces.bounces() {
        relume_visibility::Bounces::Fixed(0) => 0,
        _ => memory::BOUNCES_PER_TEXEL,
    };
    memory::RASTER_PER_TEXEL + memory::VISIBILITY_PER_TEXEL + memory::RELIGHT_PER_TEXEL + bounces + 16
}

#[derive(Serialize)]
struct CameraReport {
    eye: [f32; 3],
    forward: [f32; 3],
    up: [f32; 3],
    fov: f32,
}

impl CameraReport {
    fn new(camera: &Camera, fov: f32) -> CameraReport {
        CameraReport {
            eye: camera.eye().to_array(),
            forward: camera.forward().to_array(),
            up: camera.up().to_array(),
            fov,
        }
    }
}

/// The `--report` of `relume render`.
#[derive(Serialize)]
struct RenderReport {
    mesh: String,
    probe: String,
    probe_pixels: ProbePixels,
    width: usize,
    height: usize,
    spp: usize,
    camera: CameraReport,
    frames: Vec<String>,
    #[serde(flatten)]
    method: Option<MethodReport>,
    /// The exposure of the PNG view and frames, in stops.
    preview_exposure: f32,
    /// The mesh's own shadows under the probe, with --albedo unless `--visibility off`.
    #[serde(skip_serializing_if = "Option::is_none")]
    visibility: Option<VisibilityReport>,
    /// The bounces of the mesh's own light, with --albedo unless `--bounces 0` or `--visibility off`.
    #[serde(skip_serializing_if = "Option::is_none")]
    interreflection: Option<InterreflectionReport>,
    /// Each texture page's albedo, faces, shadows and bounces, where there are several.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pages: Vec<PageReport>,
    memory: memory::MemoryReport,
    timings_ms: Timings,
    warnings: Vec<String>,
}

/// One texture page of the `--report` of `relume render`.
#[derive(Serialize)]
struct PageReport {
    page: String,
    albedo: String,
    triangles: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    visibility: Option<VisibilityReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    interreflection: Option<InterreflectionReport>,
}

/// The passes' reports: the whole view's, where one pass covered it (one page, or every page
/// in one atlas), and each page's.
fn page_reports(
    inputs: &Inputs,
    passes: Passes,
) -> (Option<VisibilityReport>, Option<InterreflectionReport>, Vec<PageReport>) {
    let whole = passes.joint || inputs.pages.len() < 2;
    let (mut visibility, mut interreflection) =
        (passes.visibility.into_iter(), passes.interreflection.into_iter());
    let (own, bounced) =
        if whole { (visibility.next().flatten(), interreflection.next().flatten()) } else { (None, None) };
    if inputs.pages.len() < 2 {
        return (own, bounced, Vec::new());
    }
    let pages = inputs
        .pages
        .iter()
        .map(|page| PageReport {
            page: page.page.input.page_name(),
            albedo: page.page.path.display().to_string(),
            triangles: page.mesh(&inputs.mesh).triangles.len(),
            visibility: visibility.next().flatten(),
            interreflection: interreflection.next().flatten(),
        })
        .collect();
    (own, bounced, pages)
}

/// The line a finished render prints.
fn done(args: &RenderArgs, report: &RenderReport) {
    let eye = report.camera.eye;
    // The turntable's files, which the command line named only by the view's stem.
    let turntable = match report.frames.split_last() {
        Some((gif, frames @ [first, ..])) => {
            let last = &frames[frames.len() - 1];
            let frames = crate::report::counted(frames.len(), "turntable frame");
            let span = if first == last { first.clone() } else { format!("{first} … {last}") };
            format!("; {frames} {span}, and {gif}")
        }
        _ => String::new(),
    };
    say!(
        "relume: rendered {}x{} at {} spp from ({:.2}, {:.2}, {:.2}) in {:.0} ms, exposure {:+.2} EV -> {}{turntable}",
        report.width,
        report.height,
        report.spp,
        eye[0],
        eye[1],
        eye[2],
        report.timings_ms.get("render").unwrap_or(0.0),
        report.preview_exposure,
        args.output.display()
    );
}

/// Refuses textures that leave the view unsaid: both without `--compare`, or none for a mesh
/// that carries none.
fn check_textures(args: &RenderArgs, pages: &[PageInput]) -> Result<()> {
    if args.albedo.is_some() && args.texture.is_some() && !args.compare {
        bail!(
            "--texture with --albedo shows only the relit albedo; add --compare to see both side by side, or drop one"
        );
    }
    if pages.is_empty() && args.texture.is_none() {
        bail!(
            "{}: give --albedo, the diffuse map to relight, or --texture, one to show as it is; only a glTF carries its own",
            args.mesh.display()
        );
    }
    Ok(())
}

/// `relume render`
pub fn run(args: &RenderArgs) -> Result<()> {
    let pages = inputs::pages(&args.mesh, &args.mesh_input, &args.page, args.albedo())?;
    check_textures(args, &pages)?;
    let (w, h) = args.camera.size.square_or_exact();
    render_options(args, (w, h)).check()?;
    let outputs = plan(args, &pages)?;
    let estimate = memory_estimate(args, &pages)?;
    estimate.check(args.resources.limit())?;
    let stages = Stages::new(5 + args.turntable.unwrap_or(0) as u64);
    let inputs = stages.run("load", "loading", || read_inputs(args, &pages))?;
    let (min, max) = bounds(&inputs.mesh);
    let camera = camera(args, (min, max), &inputs.mesh, w as f32 / h as f32)?;
    // Before the prefilter and the shadows, which take seconds the render would throw away.
    relume_render::check_camera(&inputs.mesh, &camera)?;
    let selection = stages.run("prefilter", "prefiltering", || select(args, &inputs, (w, h)))?;
    let mut passes = stages
        .run("visibility", "tracing the mesh's own shadows", || passes(args, &inputs, selection.as_ref()))?;
    let views = Views::new(args, &inputs, (selection.as_ref(), std::mem::take(&mut passes.shadowed)), (w, h));
    let image = stages
        .run("render", "rendering", || views.render(&camera))
        .with_context(|| format!("{}: rendering", args.mesh.display()))?;
    let look = Look {
        options: WriteOptions {
            exposure: preview::stops(args.preview.exposure(), &image),
            tonemap: args.preview.tonemap().into(),
            ..Default::default()
        },
        panel: (image.width() > w).then_some(w),
    };
    let (frames, gif) = turntable_paths(args);
    stages.run("write", "writing", || -> Result<()> {
        outputs.write_image(&args.output, &look.show(&image), &look.options)?;
        if let Some(path) = &args.exr {
            let options =
                WriteOptions { pixel_type: args.pixel_type.unwrap_or_default().into(), ..Default::default() };
            outputs.write_image(path, &image, &options)?;
        }
        if args.turntable.is_some() {
            let pivot = args.camera.target.unwrap_or((min + max) * 0.5);
            turntable((&views, &look), &camera, pivot, &outputs, (&frames, &gif, &stages))?;
        }
        Ok(())
    })?;
    let warnings = render_warnings(args, &inputs, selection.as_ref(), &passes);
    let (visibility, interreflection, pages) = page_reports(&inputs, passes);
    let written =
        frames.iter().chain(args.turntable.map(|_| &gif)).map(|p| p.display().to_string()).collect();
    let report = RenderReport {
        mesh: args.mesh.display().to_string(),
        probe: args.lighting.probe.display().to_string(),
        probe_pixels: inputs.probe.pixels.clone(),
        width: image.width(),
        height: image.height(),
        spp: args.camera.spp,
        camera: CameraReport::new(&camera, args.camera.fov),
        frames: written,
        method: selection.as_ref().map(|s| MethodReport::new(s, args.lighting.method.tolerance)),
        preview_exposure: look.options.exposure,
        visibility,
        interreflection,
        pages,
        memory: memory::MemoryReport::now(estimate.bytes, args.resources.limit()),
        timings_ms: stages.finish(),
        warnings,
    };
    if let Some(path) = &args.report.report {
        outputs.write_json(path, &report)?;
    }
    outputs.commit()?;
    show_warnings(&report.warnings);
    done(args, &report);
    Ok(())
}
