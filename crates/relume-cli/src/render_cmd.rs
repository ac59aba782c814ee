//! `relume relight` (texture space) and `relume render` (camera views) under a new probe.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use glam::Vec3;
use relume_prefilter::Irradiance;
use relume_probe::io::{self, WriteOptions};
use relume_probe::{Direction, HdrImage, color};
use relume_render::{Background, Camera, Film, MipMap, RenderOptions, Surface};
use serde_json::{Value, json};

use crate::args::{RelightArgs, RenderArgs};
use crate::delight_cmd::{read_texture, select_for_mesh, stage_bar};
use crate::prefilter_cmd::{self, Selection};
use crate::probe_cmd::{self, BadPixelPolicy, parse_triple};
use crate::report::{finish, write_json};

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn method_json(s: &Selection) -> Value {
    json!({"method": s.method.name(), "params": prefilter_cmd::params_json(&s.method), "label": s.method.label(),
           "estimated_error": {"rel_rms": s.error.rel_rms, "rel_max": s.error.rel_max}})
}

/// `relume relight`
pub fn run_relight(args: &RelightArgs) -> Result<()> {
    let t_start = Instant::now();
    let bar = stage_bar(4);
    bar.set_message("loading");
    let mesh = crate::raster_cmd::load_mesh(&args.mesh, &args.mesh_input)?;
    let albedo = read_texture(&args.albedo, &args.probe_input, 1.0)?.image;
    let size = (albedo.width(), albedo.height());
    let emission = args.emission.as_ref().map(|p| read_texture(p, &args.probe_input, 1.0)).transpose()?;
    if let (Some(e), Some(path)) = (&emission, &args.emission)
        && (e.image.width(), e.image.height()) != size
    {
        bail!(
            "{}: the emission is {}x{} but the albedo is {}x{}",
            path.display(),
            e.image.width(),
            e.image.height(),
            size.0,
            size.1
        );
    }
    let input = probe_cmd::load(&args.probe, &args.probe_input, BadPixelPolicy::Reject)?;
    probe_cmd::report_warnings(&input);
    let mut inputs = vec![args.mesh.clone(), args.albedo.clone()];
    inputs.extend(args.emission.iter().cloned());
    inputs.extend(input.files.iter().cloned());
    for out in [Some(&args.output), args.png.as_ref(), args.report.as_ref()].into_iter().flatten() {
        probe_cmd::refuse_overwrite(out, &inputs)?;
    }
    let t_load = t_start.elapsed();
    bar.inc(1);

    bar.set_message("rasterising");
    let t = Instant::now();
    let raster = crate::raster_cmd::rasterize(&mesh, &args.mesh, &args.mesh_input, size, 0)?;
    let t_raster = t.elapsed();
    bar.inc(1);

    bar.set_message("prefiltering");
    let t = Instant::now();
    let selection = select_for_mesh(&input.probe, &args.method, &raster, &args.mesh)?;
    let t_prefilter = t.elapsed();
    bar.inc(1);

    bar.set_message("relighting");
    let t = Instant::now();
    let relit = relume_render::relight_texture(
        &raster,
        &albedo,
        emission.as_ref().map(|e| &e.image),
        selection.irradiance.as_ref(),
        args.gutter,
    )?;
    let t_relight = t.elapsed();
    let t = Instant::now();
    io::write_image(&args.output, &relit, &WriteOptions::default())
        .with_context(|| format!("{}: writing the relit texture", args.output.display()))?;
    if let Some(path) = &args.png {
        let preview =
            WriteOptions { exposure: args.exposure, tonemap: args.tonemap.into(), ..Default::default() };
        io::write_image(path, &relit, &preview)?;
    }
    let t_write = t.elapsed();
    bar.finish_and_clear();
    let mut report = json!({
        "mesh": args.mesh.display().to_string(),
        "albedo": args.albedo.display().to_string(),
        "probe": args.probe.display().to_string(),
        "width": size.0, "height": size.1,
        "texels_covered": raster.stats.texels_covered + raster.stats.texels_partial,
        "timings_ms": {"load": ms(t_load), "raster": ms(t_raster), "prefilter": ms(t_prefilter),
                       "relight": ms(t_relight), "write": ms(t_write), "total": ms(t_start.elapsed())},
        "warnings": selection.warnings,
    });
    if let (Value::Object(map), Value::Object(m)) = (&mut report, method_json(&selection)) {
        map.extend(m);
    }
    finish(&mut report, selection.extra.clone(), &selection.warnings);
    eprintln!(
        "relume: relit {}x{} under {} with {} (estimated max relative error {:.4}) -> {}",
        size.0,
        size.1,
        args.probe.display(),
        selection.method.label(),
        selection.error.rel_max,
        args.output.display()
    );
    if let Some(path) = &args.report {
        write_json(path, &report)?;
    }
    Ok(())
}

/// Parses `--background`.
fn parse_background(text: &str) -> Result<Background> {
    Ok(match text.trim() {
        "probe" => Background::Probe,
        "black" => Background::Color([0.0; 3]),
        other => {
            let c = parse_triple(other, "--background")
                .context("--background: expected probe, black, or R,G,B in linear radiance")?;
            if c.iter().any(|v| *v < 0.0) {
                bail!("--background {other}: colours may not be negative");
            }
            Background::Color(c)
        }
    })
}

/// The camera the arguments describe, or one that frames the mesh.
fn camera(args: &RenderArgs, min: Vec3, max: Vec3, aspect: f32) -> Result<Camera> {
    let up = Vec3::from(parse_triple(&args.up, "--up")?);
    let target = args.target.as_deref().map(|t| parse_triple(t, "--target")).transpose()?.map(Vec3::from);
    let camera = match args.eye.as_deref() {
        Some(eye) => {
            let eye = Vec3::from(parse_triple(eye, "--eye")?);
            Camera::look_at(eye, target.unwrap_or((min + max) * 0.5), up, args.fov)?
        }
        None => {
            let framed = Camera::framing(min, max, args.fov, aspect)?;
            match target {
                // Keep the framing's distance and direction, aimed at the given target.
                Some(t) => Camera::look_at(framed.eye() + t - (min + max) * 0.5, t, up, args.fov)?,
                None if up == Vec3::Y => framed,
                None => {
                    let centre = (min + max) * 0.5;
                    Camera::look_at(framed.eye(), centre, up, args.fov)?
                }
            }
        }
    };
    Ok(camera)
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

/// Two films side by side, left then right.
fn side_by_side(left: &HdrImage, right: &HdrImage) -> Result<HdrImage> {
    let (w, h) = (left.width(), left.height());
    Ok(HdrImage::from_fn(2 * w, h, |x, y| if x < w { left.get(x, y) } else { right.get(x - w, y) }))
}

/// `relume render`
pub fn run_render(args: &RenderArgs) -> Result<()> {
    let t_start = Instant::now();
    let (w, h) = crate::raster_cmd::texture_size(&args.size)?;
    let background = parse_background(&args.background)?;
    let mesh = crate::raster_cmd::load_mesh(&args.mesh, &args.mesh_input)?;
    let albedo = args.albedo.as_ref().map(|p| read_texture(p, &args.probe_input, 1.0)).transpose()?;
    let texture = args.texture.as_ref().map(|p| read_texture(p, &args.probe_input, 1.0)).transpose()?;
    if let (Some(a), Some(t), Some(path)) = (&albedo, &texture, &args.albedo)
        && (a.image.width(), a.image.height()) != (t.image.width(), t.image.height())
    {
        bail!(
            "{}: the albedo is {}x{} but the texture it is compared with is {}x{}; they must share one UV layout",
            path.display(),
            a.image.width(),
            a.image.height(),
            t.image.width(),
            t.image.height()
        );
    }
    let input = probe_cmd::load(&args.probe, &args.probe_input, BadPixelPolicy::Reject)?;
    probe_cmd::report_warnings(&input);
    let mut inputs = vec![args.mesh.clone()];
    inputs.extend(args.albedo.iter().chain(&args.texture).cloned());
    inputs.extend(input.files.iter().cloned());
    for out in [Some(&args.output), args.exr.as_ref(), args.report.as_ref()].into_iter().flatten() {
        probe_cmd::refuse_overwrite(out, &inputs)?;
    }
    let (min, max) = mesh
        .positions
        .iter()
        .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let camera = camera(args, min, max, w as f32 / h as f32)?;
    let t_load = t_start.elapsed();

    let t = Instant::now();
    let selection = match &albedo {
        Some(_) => {
            let normals: Vec<Direction> = mesh.normals.iter().filter_map(|n| Direction::new(*n)).collect();
            let step = normals.len().div_ceil(1024).max(1);
            let validation: Vec<Direction> = normals.into_iter().step_by(step).collect();
            if validation.is_empty() {
                bail!("{}: the mesh has no usable normals", args.mesh.display());
            }
            Some(prefilter_cmd::select(&input.probe, &args.method, &validation, w * h * args.spp / 3)?)
        }
        None => None,
    };
    let t_prefilter = t.elapsed();

    let t = Instant::now();
    let albedo_mip = albedo.as_ref().map(|a| MipMap::new(&a.image));
    let texture_mip = texture.as_ref().map(|t| MipMap::new(&t.image));
    let options = RenderOptions { width: w, height: h, spp: args.spp, background };
    let view = |camera: &Camera| -> Result<HdrImage> {
        let relit = match (&albedo_mip, &selection) {
            (Some(albedo), Some(s)) => {
                let irradiance: &dyn Irradiance = s.irradiance.as_ref();
                Some(relume_render::render(
                    &mesh,
                    camera,
                    &Surface::Relit { albedo, irradiance },
                    &input.probe,
                    &options,
                )?)
            }
            _ => None,
        };
        let baked = match &texture_mip {
            Some(texture) if args.compare || relit.is_none() => Some(relume_render::render(
                &mesh,
                camera,
                &Surface::Baked { texture },
                &input.probe,
                &options,
            )?),
            _ => None,
        };
        Ok(match (baked, relit) {
            (Some(Film { image: raw, .. }), Some(Film { image: lit, .. })) => side_by_side(&raw, &lit)?,
            (Some(film), None) | (None, Some(film)) => film.image,
            (None, None) => bail!("nothing to render: give --albedo or --texture"),
        })
    };
    let bar = stage_bar(1 + args.turntable.unwrap_or(0) as u64);
    bar.set_message("rendering");
    let image = view(&camera).with_context(|| format!("{}: rendering", args.mesh.display()))?;
    bar.inc(1);
    let t_render = t.elapsed();

    let t = Instant::now();
    let preview =
        WriteOptions { exposure: args.exposure, tonemap: args.tonemap.into(), ..Default::default() };
    io::write_image(&args.output, &image, &preview)
        .with_context(|| format!("{}: writing the view", args.output.display()))?;
    if let Some(path) = &args.exr {
        io::write_image(path, &image, &WriteOptions::default())?;
    }
    let mut frames_written = Vec::new();
    if let Some(n) = args.turntable {
        if n == 0 || n > 3600 {
            bail!("--turntable {n}: expected 1 to 3600 frames");
        }
        let pivot = args.target.as_deref().map(|t| parse_triple(t, "--target")).transpose()?.map(Vec3::from);
        let pivot = pivot.unwrap_or((min + max) * 0.5);
        let stem = args.output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or("view".into());
        let dir = args.output.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut frames = Vec::with_capacity(n);
        for k in 0..n {
            bar.set_message(format!("turntable frame {}/{n}", k + 1));
            let orbit = camera.orbit(pivot, 360.0 * k as f32 / n as f32)?;
            let frame = view(&orbit)?;
            let path: PathBuf = dir.join(format!("{stem}_{k:03}.png"));
            io::write_image(&path, &frame, &preview)?;
            frames.push(image::Frame::from_parts(
                rgba8(&frame, args.exposure, args.tonemap.into()),
                0,
                0,
                image::Delay::from_numer_denom_ms(1000, 24),
            ));
            frames_written.push(path.display().to_string());
            bar.inc(1);
        }
        let gif = dir.join(format!("{stem}.gif"));
        io::write_atomically(&gif, |f| {
            let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(f, 10);
            encoder.set_repeat(image::codecs::gif::Repeat::Infinite).map_err(|e| e.to_string())?;
            encoder.encode_frames(frames).map_err(|e| e.to_string())
        })?;
        frames_written.push(gif.display().to_string());
    }
    bar.finish_and_clear();
    let t_write = t.elapsed();
    let eye = camera.eye();
    let mut report = json!({
        "mesh": args.mesh.display().to_string(),
        "probe": args.probe.display().to_string(),
        "width": image.width(), "height": image.height(), "spp": args.spp,
        "camera": {"eye": eye.to_array(), "forward": camera.forward().to_array(), "up": camera.up().to_array(), "fov": args.fov},
        "frames": frames_written,
        "timings_ms": {"load": ms(t_load), "prefilter": ms(t_prefilter), "render": ms(t_render),
                       "write": ms(t_write), "total": ms(t_start.elapsed())},
    });
    let warnings = selection.as_ref().map(|s| s.warnings.clone()).unwrap_or_default();
    if let (Value::Object(map), Some(s)) = (&mut report, &selection) {
        if let Value::Object(m) = method_json(s) {
            map.extend(m);
        }
        map.insert("warnings".into(), json!(warnings));
    }
    finish(&mut report, selection.as_ref().map(|s| s.extra.clone()).unwrap_or_default(), &warnings);
    eprintln!(
        "relume: rendered {}x{} at {} spp from ({:.2}, {:.2}, {:.2}) in {:.0} ms -> {}",
        image.width(),
        image.height(),
        args.spp,
        eye.x,
        eye.y,
        eye.z,
        ms(t_render),
        args.output.display()
    );
    if let Some(path) = &args.report {
        write_json(path, &report)?;
    }
    Ok(())
}
