//! `relume render`: camera views of the mesh under a new probe, relit or with its raw texture.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use glam::Vec3;
use relume_probe::io::{self, WriteOptions};
use relume_probe::{Direction, HdrImage, Probe, color};
use relume_raster::Mesh;
use relume_render::{Camera, Film, MipMap, RenderOptions, Surface};
use serde::Serialize;

use crate::args::RenderArgs;
use crate::inputs::{self, BadPixelPolicy, LoadedProbe, ProbePixels};
use crate::lighting::{self, MESH_VALIDATION, Selection};
use crate::outputs;
use crate::report::{MethodReport, Normals, show_warnings, write_json};
use crate::stages::{Stages, Timings};
use crate::values::Background;
use crate::values::ClipLevel;

/// Everything `render` reads.
struct Inputs {
    mesh: Mesh,
    albedo: Option<HdrImage>,
    texture: Option<HdrImage>,
    probe: LoadedProbe,
}

fn read_inputs(args: &RenderArgs) -> Result<Inputs> {
    let mesh = inputs::mesh(&args.mesh, &args.mesh_input)?;
    let read = |p: &PathBuf| inputs::texture(p, &args.images, 1.0, ClipLevel(None)).map(|t| t.image);
    let albedo = args.albedo.as_ref().map(read).transpose()?;
    let texture = args.texture.as_ref().map(read).transpose()?;
    if let (Some(a), Some(t), Some(path)) = (&albedo, &texture, &args.albedo)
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

/// The camera the arguments describe, or one that frames the box `[min, max]`.
fn camera(args: &RenderArgs, (min, max): (Vec3, Vec3), aspect: f32) -> Result<Camera> {
    let c = &args.camera;
    let centre = (min + max) * 0.5;
    Ok(match c.eye {
        Some(eye) => Camera::look_at(eye, c.target.unwrap_or(centre), c.up, c.fov)?,
        None => {
            let framed = Camera::framing(min, max, c.fov, aspect)?;
            match c.target {
                // Keep the framing's distance and direction, aimed at the given target.
                Some(t) => Camera::look_at(framed.eye() + t - centre, t, c.up, c.fov)?,
                None if c.up == Vec3::Y => framed,
                None => Camera::look_at(framed.eye(), centre, c.up, c.fov)?,
            }
        }
    })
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

/// What one view shows: the relit diffuse map, the raw texture, or both side by side.
struct Views<'a> {
    mesh: &'a Mesh,
    probe: &'a Probe,
    albedo: Option<MipMap>,
    texture: Option<MipMap>,
    selection: Option<&'a Selection>,
    compare: bool,
    options: RenderOptions,
}

impl<'a> Views<'a> {
    fn new(
        args: &RenderArgs,
        inputs: &'a Inputs,
        selection: Option<&'a Selection>,
        (w, h): (usize, usize),
    ) -> Self {
        let background = match args.camera.background {
            Background::Probe => relume_render::Background::Probe,
            Background::Color(c) => relume_render::Background::Color(c),
        };
        Views {
            mesh: &inputs.mesh,
            probe: &inputs.probe.probe,
            albedo: inputs.albedo.as_ref().map(MipMap::new),
            texture: inputs.texture.as_ref().map(MipMap::new),
            selection,
            compare: args.compare,
            options: RenderOptions { width: w, height: h, spp: args.camera.spp, background },
        }
    }

    fn film(&self, camera: &Camera, surface: &Surface) -> Result<Film> {
        Ok(relume_render::render(self.mesh, camera, surface, self.probe, &self.options)?)
    }

    /// The view from `camera`.
    fn render(&self, camera: &Camera) -> Result<HdrImage> {
        let relit = match (&self.albedo, self.selection) {
            (Some(albedo), Some(s)) => {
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

/// `n` frames orbiting the up axis through the pivot, as `STEM_000.png …` and `STEM.gif`;
/// returns the paths written.
fn turntable(
    args: &RenderArgs,
    views: &Views,
    camera: &Camera,
    pivot: Vec3,
    n: usize,
    stages: &Stages,
) -> Result<Vec<String>> {
    let stem = args.output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or("view".into());
    let dir = args.output.parent().map(Path::to_path_buf).unwrap_or_default();
    let preview = preview_options(args);
    let (mut frames, mut written) = (Vec::with_capacity(n), Vec::with_capacity(n + 1));
    for k in 0..n {
        stages.note(format!("turntable frame {}/{n}", k + 1));
        let frame = views.render(&camera.orbit(pivot, 360.0 * k as f32 / n as f32)?)?;
        let path: PathBuf = dir.join(format!("{stem}_{k:03}.png"));
        io::write_image(&path, &frame, &preview)?;
        let rgba = rgba8(&frame, args.preview.exposure, args.preview.tonemap.into());
        frames.push(image::Frame::from_parts(rgba, 0, 0, image::Delay::from_numer_denom_ms(1000, 24)));
        written.push(path.display().to_string());
        stages.step();
    }
    let gif = dir.join(format!("{stem}.gif"));
    io::write_atomically(&gif, |f| {
        let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(f, 10);
        encoder.set_repeat(image::codecs::gif::Repeat::Infinite).map_err(|e| e.to_string())?;
        encoder.encode_frames(frames).map_err(|e| e.to_string())
    })?;
    written.push(gif.display().to_string());
    Ok(written)
}

fn preview_options(args: &RenderArgs) -> WriteOptions {
    WriteOptions {
        exposure: args.preview.exposure,
        tonemap: args.preview.tonemap.into(),
        ..Default::default()
    }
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
    timings_ms: Timings,
    warnings: Vec<String>,
}

/// `relume render`
pub fn run(args: &RenderArgs) -> Result<()> {
    let stages = Stages::new(4 + args.turntable.unwrap_or(0) as u64);
    let (w, h) = args.camera.size.square_or_exact();
    let inputs = stages.run("load", "loading", || read_inputs(args))?;
    let mut paths = vec![args.mesh.clone()];
    paths.extend(args.albedo.iter().chain(&args.texture).cloned());
    paths.extend(inputs.probe.files.iter().cloned());
    let planned: Vec<&Path> = [Some(&args.output), args.exr.as_ref(), args.report.report.as_ref()]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    outputs::refuse_overwrite(&planned, &paths)?;
    let (min, max) = bounds(&inputs.mesh);
    let camera = camera(args, (min, max), w as f32 / h as f32)?;
    let selection = stages.run("prefilter", "prefiltering", || select(args, &inputs, (w, h)))?;
    let views = Views::new(args, &inputs, selection.as_ref(), (w, h));
    let image = stages
        .run("render", "rendering", || views.render(&camera))
        .with_context(|| format!("{}: rendering", args.mesh.display()))?;
    let frames = stages.run("write", "writing", || -> Result<Vec<String>> {
        io::write_image(&args.output, &image, &preview_options(args))?;
        if let Some(path) = &args.exr {
            io::write_image(
                path,
                &image,
                &WriteOptions { pixel_type: args.pixel_type.into(), ..Default::default() },
            )?;
        }
        match args.turntable {
            Some(n) => turntable(
                args,
                &views,
                &camera,
                args.camera.target.unwrap_or((min + max) * 0.5),
                n as usize,
                &stages,
            ),
            None => Ok(Vec::new()),
        }
    })?;
    let timings = stages.finish();
    let mut warnings = inputs::probe_warnings(&inputs.probe);
    warnings.extend(selection.iter().flat_map(|s| s.warnings.iter().cloned()));
    warnings.extend(inputs::mesh_warnings(&inputs.mesh, &args.mesh));
    show_warnings(&warnings);
    let eye = camera.eye();
    eprintln!(
        "relume: rendered {}x{} at {} spp from ({:.2}, {:.2}, {:.2}) in {:.0} ms -> {}",
        image.width(),
        image.height(),
        args.camera.spp,
        eye.x,
        eye.y,
        eye.z,
        timings.get("render").unwrap_or(0.0),
        args.output.display()
    );
    let report = RenderReport {
        mesh: args.mesh.display().to_string(),
        probe: args.lighting.probe.display().to_string(),
        probe_pixels: inputs.probe.pixels.clone(),
        width: image.width(),
        height: image.height(),
        spp: args.camera.spp,
        camera: CameraReport::new(&camera, args.camera.fov),
        frames,
        method: selection.as_ref().map(|s| MethodReport::new(s, args.lighting.method.tolerance)),
        timings_ms: timings,
        warnings,
    };
    if let Some(path) = &args.report.report {
        write_json(path, &report)?;
    }
    Ok(())
}
