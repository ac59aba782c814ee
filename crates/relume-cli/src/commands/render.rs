//! `relume render`: camera views of the mesh under a new probe, relit or with its raw texture.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use glam::Vec3;
use relume_probe::io::{self, WriteOptions};
use relume_probe::{Direction, HdrImage, Probe, color};
use relume_raster::{Mesh, Positions};
use relume_render::{Camera, Film, MipMap, RenderOptions, Surface};
use serde::Serialize;

use crate::args::{RenderArgs, VisibilityArg};
use crate::inputs::{self, BadPixelPolicy, LoadedProbe, ProbePixels};
use crate::lighting::{self, MESH_VALIDATION, Selection};
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::preview;
use crate::report::{MethodReport, Normals, show_warnings};
use crate::stages::{Stages, Timings};
use crate::values::Background;
use crate::values::ClipLevel;
use crate::visibility::{self, InterreflectionReport, VisibilityReport};

/// Everything `render` reads.
struct Inputs {
    mesh: Mesh,
    albedo: Option<HdrImage>,
    texture: Option<HdrImage>,
    probe: LoadedProbe,
}

fn read_inputs(args: &RenderArgs) -> Result<Inputs> {
    let mesh = inputs::mesh(&args.mesh, &args.mesh_input)?;
    let picked = inputs::load_options(&args.mesh_input);
    let read = |p: &Path| inputs::texture(p, (&args.images, &picked), 1.0, ClipLevel(None)).map(|t| t.image);
    let albedo = args.albedo().map(read).transpose()?;
    let texture = args.texture.as_deref().map(read).transpose()?;
    if let (Some(a), Some(t), Some(path)) = (&albedo, &texture, args.albedo())
        && (a.width(), a.height()) != (t.width(), t.height())
    {
        bail!(
            "{}: the albedo is {}x{} but the texture it is compared with is {}x{}; they must share one UV layout",
            path.display(),
            a.width(),
            a.height(),
            t.width(),
            t.height()
        );
    }
    let l = &args.lighting;
    let probe = inputs::probe(&l.probe, &l.probe_input, &args.images, BadPixelPolicy::Refuse)?;
    Ok(Inputs { mesh, albedo, texture, probe })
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
    visibility: Option<&visibility::VisibilityReport>,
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
    warnings.extend(inputs::mesh_warnings(&inputs.mesh, &args.mesh));
    if let (Some(albedo), Some(path)) = (&inputs.albedo, args.albedo()) {
        warnings.extend(inputs::albedo_warnings(albedo, path));
    }
    warnings.extend(visibility.into_iter().flat_map(|v| visibility::warnings(v, &args.mesh_input)));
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

/// The relit lighting, when there is an albedo to relight: validated on the mesh's normals.
fn select(args: &RenderArgs, inputs: &Inputs, (w, h): (usize, usize)) -> Result<Option<Selection>> {
    if inputs.albedo.is_none() {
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

/// With `--visibility` and an albedo: the mesh's shadows under the probe, and the relit texture
/// that carries them when any texel is shaded (`None` keeps the per-pixel relighting, unchanged).
fn shadowed(args: &RenderArgs, inputs: &Inputs, selection: Option<&Selection>) -> Result<Option<Shaded>> {
    let (Some(albedo), Some(selection)) = (&inputs.albedo, selection) else { return Ok(None) };
    // Without visibility the albedo's raster is not needed at all.
    if args.visibility.visibility == VisibilityArg::Off {
        return Ok(None);
    }
    let size = (albedo.width(), albedo.height());
    let raster = inputs::raster(&inputs.mesh, &args.mesh, &args.mesh_input, size, (0, Positions::Keep))?;
    let tolerance = args.lighting.method.tolerance;
    let Some(shadows) = visibility::shadows(
        args.visibility.visibility,
        &inputs.mesh,
        (&args.mesh, &args.mesh_input),
        &raster,
        &inputs.probe.probe,
        tolerance,
    )?
    else {
        return Ok(None);
    };
    let blocked = &shadows.visibility.blocked;
    if blocked.iter().all(|b| *b == [0.0; 3]) {
        return Ok(Some((None, shadows.report, None)));
    }
    let (relit, bounced) = visibility::relit(
        (&inputs.mesh, &raster),
        (albedo, None),
        (selection.irradiance.as_ref(), Some(&shadows)),
        (args.bounces.bounces(), RELIT_GUTTER),
    )?;
    if let Some(r) = &bounced {
        say!("relume: interreflection: {}", r.verdict);
    }
    Ok(Some((Some(relit), shadows.report, bounced)))
}

/// The relit texture with the mesh's shadows and light on itself (`None` where no texel is
/// shaded), and what the visibility pass and the bounces report.
type Shaded = (Option<HdrImage>, VisibilityReport, Option<InterreflectionReport>);

/// Texels of gutter around the shadowed texture's islands, so that mip-mapped reads at
/// silhouettes stay on surface.
const RELIT_GUTTER: usize = 8;

/// What one view shows: the relit diffuse map, the raw texture, or both side by side.
struct Views<'a> {
    mesh: &'a Mesh,
    probe: &'a Probe,
    albedo: Option<MipMap>,
    /// With visibility, the relit texture with the mesh's own shadows, shown as it is.
    shadowed: Option<MipMap>,
    texture: Option<MipMap>,
    selection: Option<&'a Selection>,
    compare: bool,
    options: RenderOptions,
}

impl<'a> Views<'a> {
    fn new(
        args: &RenderArgs,
        inputs: &'a Inputs,
        (selection, shadowed): (Option<&'a Selection>, Option<HdrImage>),
        (w, h): (usize, usize),
    ) -> Self {
        Views {
            mesh: &inputs.mesh,
            probe: &inputs.probe.probe,
            albedo: inputs.albedo.as_ref().map(MipMap::new),
            shadowed: shadowed.as_ref().map(MipMap::new),
            texture: inputs.texture.as_ref().map(MipMap::new),
            selection,
            compare: args.compare,
            options: render_options(args, (w, h)),
        }
    }

    fn film(&self, camera: &Camera, surface: &Surface) -> Result<Film> {
        Ok(relume_render::render(self.mesh, camera, surface, self.probe, &self.options)?)
    }

    /// The view from `camera`.
    fn render(&self, camera: &Camera) -> Result<HdrImage> {
        let relit = match (&self.shadowed, &self.albedo, self.selection) {
            (Some(texture), _, _) => Some(self.film(camera, &Surface::Baked { texture })?.image),
            (None, Some(albedo), Some(s)) => {
                Some(self.film(camera, &Surface::Relit { albedo, irradiance: s.irradiance.as_ref() })?.image)
            }
            _ => None,
        };
        let baked = match &self.texture {
            Some(texture) if self.compare || relit.is_none() => {
                Some(self.film(camera, &Surface::Baked { texture })?.image)
            }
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
fn plan(args: &RenderArgs) -> Result<Outputs> {
    let (frames, gif) = turntable_paths(args);
    let mut planned = vec![(args.output.as_path(), Kind::Image)];
    planned.extend(args.exr.as_deref().map(|p| (p, Kind::Image)));
    planned.extend(frames.iter().map(|p| (p.as_path(), Kind::Image)));
    if args.turntable.is_some() {
        planned.push((gif.as_path(), Kind::Other));
    }
    planned.extend(args.report.report.as_deref().map(|p| (p, Kind::Other)));
    let mut inputs = vec![args.mesh.clone()];
    inputs.extend(args.albedo().into_iter().chain(args.texture.as_deref()).map(Path::to_path_buf));
    let l = &args.lighting;
    inputs.extend(inputs::probe_files(&l.probe, &l.probe_input)?);
    Outputs::plan(&planned, &inputs)
}

/// What rendering needs at its peak: the mesh, the textures and their mip maps, the probe and
/// its sources, the film of each panel, and the turntable's frames kept for the GIF.
fn memory_estimate(args: &RenderArgs) -> Result<memory::Estimate> {
    let l = &args.lighting;
    let probe_files = inputs::probe_files(&l.probe, &l.probe_input)?;
    memory::refuse_oversized(
        args.albedo()
            .into_iter()
            .chain(args.texture.as_deref())
            .chain(probe_files.iter().map(PathBuf::as_path)),
        args.images.max_pixels,
    )?;
    let probe = memory::probe(&probe_files);
    let picked = inputs::load_options(&args.mesh_input);
    let albedo = args.albedo().map(|p| memory::TextureSize::of(p, &picked));
    let texture = args.texture.as_deref().map(|p| memory::TextureSize::of(p, &picked));
    for t in albedo.iter().chain(&texture) {
        t.refuse_oversized(args.images.max_pixels)?;
    }
    let textures: memory::Cost = albedo.iter().chain(&texture).map(memory::TextureSize::cost).sum();
    // A mip map adds a third of its texture.
    let mips: u64 = albedo.iter().chain(&texture).map(|t| 16 * t.pixels()).sum();
    let (w, h) = args.camera.size.square_or_exact();
    let panels = if args.compare { 2 } else { 1 };
    // Each panel's film; a GIF frame keeps 4 bytes a pixel until the GIF is written.
    let per_pixel = panels * (memory::FILM_PER_PIXEL + 4 * args.turntable.unwrap_or(0) as u64);
    let inputs = memory::mesh(&args.mesh) + probe + textures;
    let shadows = albedo.as_ref().map_or(0, |a| shadows_per_texel(args) * a.pixels());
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
    memory: memory::MemoryReport,
    timings_ms: Timings,
    warnings: Vec<String>,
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
fn check_textures(args: &RenderArgs) -> Result<()> {
    if args.albedo.is_some() && args.texture.is_some() && !args.compare {
        bail!(
            "--texture with --albedo shows only the relit albedo; add --compare to see both side by side, or drop one"
        );
    }
    if args.albedo().is_none() && args.texture.is_none() {
        bail!(
            "{}: give --albedo, the diffuse map to relight, or --texture, one to show as it is; only a glTF carries its own",
            args.mesh.display()
        );
    }
    Ok(())
}

/// `relume render`
pub fn run(args: &RenderArgs) -> Result<()> {
    check_textures(args)?;
    let (w, h) = args.camera.size.square_or_exact();
    render_options(args, (w, h)).check()?;
    let outputs = plan(args)?;
    let estimate = memory_estimate(args)?;
    estimate.check(args.resources.limit())?;
    let stages = Stages::new(5 + args.turntable.unwrap_or(0) as u64);
    let inputs = stages.run("load", "loading", || read_inputs(args))?;
    let (min, max) = bounds(&inputs.mesh);
    let camera = camera(args, (min, max), &inputs.mesh, w as f32 / h as f32)?;
    // Before the prefilter and the shadows, which take seconds the render would throw away.
    relume_render::check_camera(&inputs.mesh, &camera)?;
    let selection = stages.run("prefilter", "prefiltering", || select(args, &inputs, (w, h)))?;
    let shadows = stages.run("visibility", "tracing the mesh's own shadows", || {
        shadowed(args, &inputs, selection.as_ref())
    })?;
    let (shadowed, visibility, interreflection) = match shadows {
        Some((texture, visibility, bounced)) => (texture, Some(visibility), bounced),
        None => (None, None, None),
    };
    let views = Views::new(args, &inputs, (selection.as_ref(), shadowed), (w, h));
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
    let warnings = render_warnings(args, &inputs, selection.as_ref(), visibility.as_ref());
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
