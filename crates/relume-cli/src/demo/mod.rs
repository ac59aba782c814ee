//! `relume demo`: the whole method on a generated world, so that a newcomer needs no files.
//!
//! 1. A "captured" radiance texture of a bumpy sphere under probe A (a Preetham sky with a sun),
//!    its valleys shading its slopes and lighting each other, with 1% sensor noise and an
//!    exposure the solver is not told.
//! 2. Probe A as the paper's input: a mirror ball.
//! 3. The diffuse map from the capture and the ball, calibrated on a grey card in the texture:
//!    with the paper's model, with the mesh's own shadows, and with its light on itself too.
//! 4. Relit under probe B (a studio), in texture space and from a camera, beside the raw
//!    capture and the ground truth: the paper's fig. 3 with one frame more, as `panel.png`.

mod bracket;
mod report;
mod scene;
mod session;

use std::path::{Path, PathBuf};

use anyhow::Result;
use relume_albedo::{Calibration, Captured, Fill, Indirect, Solution, SolveOptions, TexelStatus};
use relume_prefilter::{Irradiance, Method, auto, build};
use relume_probe::io::WriteOptions;
use relume_probe::{HdrImage, Mapping, Probe, Rotation, color::Tonemap};
use relume_raster::RasterOptions;
use relume_render::{Background, Camera, MipMap, RenderOptions, Surface};
use relume_visibility::{Bounces, Lights, Mode, Occluders, Transport, Visibility, bounce, texel_visibility};

use self::report::report;
use crate::args::DemoArgs;
use crate::lighting::{MESH_VALIDATION, texel_normals};
use crate::outputs::{Kind, Outputs};
use crate::stages::Stages;

/// Texture and view sizes: small enough to finish in seconds.
const TEXTURE: (usize, usize) = (512, 256);
const VIEW: usize = 384;
/// The capture's exposure, which the solver recovers from the grey card.
const EXPOSURE: f32 = 0.43;
/// Relative sensor noise per texel and channel (standard deviation).
const NOISE: f32 = 0.01;

/// A deterministic, roughly Gaussian number with mean 0 and deviation 1 for texel `i`, channel `c`.
fn noise(i: usize, c: usize) -> f32 {
    let mut z = (i as u64 * 3 + c as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut sum = 0.0;
    for _ in 0..3 {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        sum += (z >> 40) as f32 / (1u64 << 24) as f32;
    }
    // The sum of three uniforms has mean 1.5 and variance 1/4.
    (sum - 1.5) * 2.0
}

/// The generated world: two probes, the sky as a mirror ball, the mesh, its raster, its
/// occluders and its true albedo.
struct World {
    sky: Probe,
    studio: Probe,
    /// The mirror ball merged from its five shots: what the solver sees.
    ball: Probe,
    /// The mirror ball as rendered, before the shots: the walkthrough's photo.
    rendered_ball: Probe,
    mesh: relume_raster::Mesh,
    raster: relume_raster::UvRaster,
    occluders: Occluders,
    /// Where the mesh sends its light on itself: every shaded texel traced, as for the truth.
    transport: Transport,
    truth: HdrImage,
}

/// The mesh's shadows under `probe`: every shaded texel traced for the world's truth, `auto`
/// for what the solver does.
fn shadows(world: &World, probe: &Probe, mode: Mode) -> Result<Visibility> {
    let lights = Lights::from_probe(probe)?;
    Ok(texel_visibility(&world.occluders, &world.mesh, &world.raster, &lights, mode))
}

/// `albedo` relit in texture space under `lighting` with the mesh's shadows `blocked` and every
/// bounce of its light on itself, until converged.
fn relit_with_bounces(
    world: &World,
    albedo: &HdrImage,
    (lighting, blocked): (&dyn Irradiance, &[[f32; 3]]),
    gutter: usize,
) -> Result<HdrImage> {
    let direct =
        relume_render::relight_texture(&world.raster, albedo, None, (lighting, Some(blocked), None), 0)?;
    let lit = bounce(&world.transport, albedo.pixels(), direct.pixels(), Bounces::Auto);
    let shading = (lighting, Some(blocked), Some(lit.indirect.as_slice()));
    Ok(relume_render::relight_texture(&world.raster, albedo, None, shading, gutter)?)
}

/// What the solver's visibility runs as.
const SOLVER_VISIBILITY: Mode = Mode::Auto { tolerance: 0.005 };

/// Texel centre `(x, y)` as a UV.
fn uv(x: usize, y: usize) -> (f32, f32) {
    ((x as f32 + 0.5) / TEXTURE.0 as f32, (y as f32 + 0.5) / TEXTURE.1 as f32)
}

/// The sky, the studio, and the sky as a mirror ball photographed at five exposures and
/// merged back.
fn probes() -> Result<(Probe, Probe, [Probe; 2], bracket::BallCapture)> {
    let sky = Probe::new(scene::sky(512), Mapping::LatLong, Rotation::IDENTITY)?;
    let studio = Probe::new(scene::studio(512), Mapping::LatLong, Rotation::IDENTITY)?;
    let rendered = sky.resample(Mapping::MirrorBall, 384, 384, Rotation::IDENTITY)?;
    let (ball, capture) = bracket::photographed(&rendered)?;
    Ok((sky, studio, [ball, rendered], capture))
}

fn geometry() -> Result<(relume_raster::Mesh, relume_raster::UvRaster, HdrImage)> {
    let mesh = scene::mesh();
    let (tw, th) = TEXTURE;
    let raster = relume_raster::rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(tw, th) })?;
    let truth = HdrImage::from_fn(tw, th, |x, y| {
        let (u, v) = uv(x, y);
        scene::albedo(u, v)
    });
    Ok((mesh, raster, truth))
}

/// The world the camera saw: the lat-long sky integrated by a fine exact table (not by the
/// method the solver will choose), less what the mesh shades, plus every bounce of the light
/// it throws on itself, with noise and an exposure the solver is not told.
fn capture(world: &World, sky_shadows: &Visibility) -> Result<HdrImage> {
    let lighting = build(&world.sky, &WORLD_LIGHTING)?;
    let mut captured = relit_with_bounces(world, &world.truth, (lighting.as_ref(), &sky_shadows.blocked), 0)?;
    for (i, p) in captured.pixels_mut().iter_mut().enumerate() {
        for c in 0..3 {
            p[c] = (p[c] * EXPOSURE * (1.0 + NOISE * noise(i, c))).max(0.0);
        }
    }
    Ok(captured)
}

/// How the demo's lighting of the world is computed: a fine exact table.
const WORLD_LIGHTING: Method = Method::Table { level: 2, face: 48 };

/// The grey card's texels.
fn card() -> Vec<bool> {
    let (tw, th) = TEXTURE;
    (0..tw * th)
        .map(|i| {
            let (u, v) = uv(i % tw, i / tw);
            scene::grey_card(u, v)
        })
        .collect()
}

/// The paper's method on the capture: auto irradiance from the mirror ball, the solve
/// calibrated on the grey card, filled and grown; less the light the mesh blocks and plus the
/// light it throws on itself, when given.
fn delight(
    world: &World,
    captured: &HdrImage,
    card: &[bool],
    (choice, shade, indirect): (&auto::Choice, Option<&[[f32; 3]]>, Option<Indirect>),
) -> Result<Solution> {
    let options = SolveOptions {
        calibration: Some(Calibration { value: 0.18, mask: card }),
        blocked: shade,
        indirect,
        ..Default::default()
    };
    let capture = Captured { radiance: captured, emission: None, clipped: None };
    let mut solution = relume_albedo::solve(
        world.raster.clone(),
        &capture,
        choice.irradiance.as_ref(),
        &world.ball,
        &options,
    )?;
    relume_albedo::fill(&mut solution, Fill::PushPull);
    relume_albedo::dilate_gutter(&mut solution, 8);
    Ok(solution)
}

/// The capture delit with the paper's model, with the mesh's shadows as the solver traces them,
/// and with the light the mesh throws on itself too.
fn delight_three_ways(
    world: &World,
    captured: &HdrImage,
    card: &[bool],
    choice: &auto::Choice,
) -> Result<(Solution, Solution, Solution)> {
    let vis = shadows(world, &world.ball, SOLVER_VISIBILITY)?;
    let paper = delight(world, captured, card, (choice, None, None))?;
    let shadowed = delight(world, captured, card, (choice, Some(&vis.blocked), None))?;
    let transport = Transport::new(&world.occluders, &world.mesh, &world.raster, &vis);
    let light = transport.gather(captured.pixels());
    let untrusted = transport.filled_share();
    let indirect = Indirect { light: &light, untrusted: &untrusted };
    let full = delight(world, captured, card, (choice, Some(&vis.blocked), Some(indirect)))?;
    Ok((paper, shadowed, full))
}

/// Mean and 95th percentile of the relative albedo error over valid texels off the card.
fn albedo_error(solution: &Solution, truth: &HdrImage, card: &[bool]) -> (f64, f64) {
    let mut errors: Vec<f64> = Vec::new();
    for i in 0..truth.pixels().len() {
        if solution.status[i] == TexelStatus::Valid && !card[i] {
            let (a, r) = (solution.albedo.pixels()[i], truth.pixels()[i]);
            for c in 0..3 {
                errors.push(((a[c] - r[c]).abs() / r[c]) as f64);
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let mean = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    (mean, errors.get(errors.len() * 95 / 100).copied().unwrap_or(0.0))
}

/// The three camera views of the panel and the relit view's error against the truth's.
struct Views {
    panel: HdrImage,
    view_error: f64,
    raw_gain: f32,
}

/// The mean luminance of a film's fully covered pixels.
fn mean_on_object(film: &relume_render::Film) -> f64 {
    let (sum, n) = film
        .image
        .pixels()
        .iter()
        .zip(&film.coverage)
        .filter(|(_, c)| **c == 1.0)
        .fold((0.0f64, 0usize), |(s, n), (p, _)| (s + relume_probe::luminance(*p) as f64, n + 1));
    sum / n.max(1) as f64
}

/// What the panel shows, in texture space: the capture, the paper's albedo (no shadows), and
/// the studio's light with the mesh's shadows on the solved albedo and on the true one.
struct Frames<'a> {
    captured: &'a HdrImage,
    paper: &'a HdrImage,
    relit: &'a HdrImage,
    truth: &'a HdrImage,
}

/// Raw capture, the paper's relit albedo, the relit albedo with visibility, and the ground
/// truth in the studio, from one camera.
fn views(world: &World, frames: &Frames, studio: &dyn Irradiance) -> Result<Views> {
    let (min, max) = world
        .mesh
        .positions
        .iter()
        .fold((glam::Vec3::splat(f32::INFINITY), glam::Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let camera = Camera::framing(min, max, 35.0, 1.0)?;
    let options = RenderOptions { width: VIEW, height: VIEW, spp: 4, background: Background::Probe };
    let mips = [scaled(frames.captured, 1.0 / EXPOSURE), frames.relit.clone(), frames.truth.clone()]
        .map(|i| MipMap::new(&i));
    let paper_mip = MipMap::new(frames.paper);
    let view =
        |surface: &Surface| relume_render::render(&world.mesh, &camera, surface, &world.studio, &options);
    let mut raw = view(&Surface::Baked { texture: &mips[0] })?;
    let paper = view(&Surface::Relit { albedo: &paper_mip, irradiance: studio })?;
    let lit = view(&Surface::Baked { texture: &mips[1] })?;
    let real = view(&Surface::Baked { texture: &mips[2] })?;
    // The raw capture is in the sky's units, far brighter than the studio: match its mean to
    // the relit view's so that the panel compares the lighting baked into it, not its exposure.
    let raw_gain = (mean_on_object(&lit) / mean_on_object(&raw).max(1e-12)) as f32;
    for (p, c) in raw.image.pixels_mut().iter_mut().zip(&raw.coverage) {
        *p = p.map(|v| v * (c * raw_gain + (1.0 - c)));
    }
    let panel = HdrImage::from_fn(4 * VIEW, VIEW, |x, y| {
        let films = [&raw.image, &paper.image, &lit.image, &real.image];
        films[x / VIEW].get(x % VIEW, y)
    });
    let mut errors: Vec<f64> = Vec::new();
    for i in 0..VIEW * VIEW {
        if lit.coverage[i] == 1.0 {
            let (a, r) = (lit.image.pixels()[i], real.image.pixels()[i]);
            for c in 0..3 {
                errors.push(((a[c] - r[c]).abs() / r[c].max(1e-4)) as f64);
            }
        }
    }
    let view_error = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    Ok(Views { panel, view_error, raw_gain })
}

/// The files the demo writes into its folder; the walkthrough's go into `session/`.
const FILES: [&str; 16] = [
    "probe_a_sky.exr",
    "probe_a_sky.png",
    "probe_a_mirrorball.exr",
    "probe_a_mirrorball.png",
    "probe_b_studio.exr",
    "probe_b_studio.png",
    "captured.exr",
    "albedo_truth.exr",
    "albedo.exr",
    "albedo.png",
    "asset.glb",
    "confidence.png",
    "relit_studio.exr",
    "panel.exr",
    "panel.png",
    "report.json",
];

/// Plans every file of the demo and the walkthrough, creating the folders.
fn plan(out: &Path) -> Result<Outputs> {
    let session = out.join("session");
    let paths: Vec<(PathBuf, Kind)> = FILES
        .iter()
        .map(|f| out.join(f))
        .chain(session::FILES.iter().map(|f| session.join(f)))
        .map(|p| {
            let kind = match p.extension().and_then(|e| e.to_str()) {
                Some("json" | "obj" | "jpg" | "glb") => Kind::Other,
                _ => Kind::Image,
            };
            (p, kind)
        })
        .collect();
    let planned: Vec<(&Path, Kind)> = paths.iter().map(|(p, k)| (p.as_path(), *k)).collect();
    Outputs::plan_in(&planned, &[], &[out, &session])
}

/// Every image the demo writes into `out`.
fn write_images(
    out: &Path,
    outputs: &Outputs,
    world: &World,
    solution: &Solution,
    images: [&HdrImage; 3],
) -> Result<()> {
    let [captured, relit, panel] = images;
    let exr = WriteOptions::default();
    let latlong = WriteOptions { mapping: Some(Mapping::LatLong), ..exr };
    let shown = WriteOptions { exposure: -1.0, ..exr };
    let plain = WriteOptions { tonemap: Tonemap::Clamp, ..exr };
    let write = |name: &str, image: &HdrImage, options: &WriteOptions| {
        outputs.write_image(&out.join(name), image, options)
    };
    write("probe_a_sky.exr", world.sky.image(), &latlong)?;
    write("probe_a_sky.png", world.sky.image(), &shown)?;
    write("probe_a_mirrorball.exr", world.ball.image(), &exr)?;
    write("probe_a_mirrorball.png", world.ball.image(), &shown)?;
    write("probe_b_studio.exr", world.studio.image(), &latlong)?;
    write("probe_b_studio.png", world.studio.image(), &shown)?;
    write("captured.exr", captured, &exr)?;
    write("albedo_truth.exr", &world.truth, &exr)?;
    write("albedo.exr", &solution.albedo, &exr)?;
    write("albedo.png", &solution.albedo, &plain)?;
    outputs.write_asset(&out.join("asset.glb"), &[("albedo", &world.mesh, &solution.albedo)])?;
    let (tw, th) = TEXTURE;
    let confidence = HdrImage::new(tw, th, solution.confidence.iter().map(|c| [*c; 3]).collect())?;
    write("confidence.png", &confidence, &plain)?;
    write("relit_studio.exr", relit, &exr)?;
    write("panel.exr", panel, &exr)?;
    write("panel.png", panel, &WriteOptions { exposure: 1.0, ..exr })
}

/// The walkthrough's inputs into `out/session`: the ball photo, the scan and its JPEG in the
/// sky's units (the exposure undone), and the studio as a Radiance file.
fn write_session(out: &Path, outputs: &Outputs, world: &World, captured: &HdrImage) -> Result<()> {
    let dir = out.join("session");
    outputs.write_image(
        &dir.join("room_ball.exr"),
        &session::ball_photo(world.rendered_ball.image()),
        &WriteOptions::default(),
    )?;
    outputs.write_with(&dir.join("scan.obj"), |f| session::obj(&world.mesh, f))?;
    outputs
        .write_with(&dir.join("scan_texture.jpg"), |f| session::jpeg(&scaled(captured, 1.0 / EXPOSURE), f))?;
    let latlong = WriteOptions { mapping: Some(Mapping::LatLong), ..WriteOptions::default() };
    outputs.write_image(&dir.join("studio.hdr"), world.studio.image(), &latlong)
}

/// The solved albedo and the true one relit under the studio with its shadows, and the method.
fn relight(
    world: &World,
    solution: &Solution,
    (validation, count): (&[relume_probe::Direction], usize),
) -> Result<(HdrImage, HdrImage, auto::Choice)> {
    let choice = auto::choose(&world.studio, 0.01, validation, count)?;
    // One pass serves both: the studio's shadows are the same on either albedo.
    let shade = shadows(world, &world.studio, Mode::On)?.blocked;
    let relit = relit_with_bounces(world, &solution.albedo, (choice.irradiance.as_ref(), &shade), 8)?;
    let truth_lighting = build(&world.studio, &WORLD_LIGHTING)?;
    let truth = relit_with_bounces(world, &world.truth, (truth_lighting.as_ref(), &shade), 8)?;
    Ok((relit, truth, choice))
}

/// `relume demo`
pub fn run(args: &DemoArgs) -> Result<()> {
    let out = &args.output;
    let outputs = plan(out)?;
    let stages = Stages::new(7);
    let (sky, studio, [ball, rendered_ball], ball_capture) = stages.run(
        "probes",
        "probes: a Preetham sky, a studio, and the sky's mirror ball shot at five exposures and merged",
        probes,
    )?;
    let (mesh, raster, truth) = stages.run("raster", "mesh, UV raster and the true albedo", geometry)?;
    let occluders = Occluders::new(&mesh)?;
    let sky_shadows = texel_visibility(&occluders, &mesh, &raster, &Lights::from_probe(&sky)?, Mode::On);
    let transport = Transport::new(&occluders, &mesh, &raster, &sky_shadows);
    let world = World { sky, studio, ball, rendered_ball, mesh, raster, occluders, transport, truth };
    let captured =
        stages.run("capture", "capturing the texture under the sky, with its shadows and bounces", || {
            capture(&world, &sky_shadows)
        })?;
    let card = card();
    let (validation, count) = texel_normals(&world.raster, MESH_VALIDATION);
    let choice_a = auto::choose(&world.ball, 0.01, &validation, count)?;
    let (paper, shadowed, solution) = stages.run(
        "delight",
        "delighting from the mirror ball: the paper's model, with shadows, and with interreflection",
        || delight_three_ways(&world, &captured, &card, &choice_a),
    )?;
    let (mean_error, p95_error) = albedo_error(&solution, &world.truth, &card);
    let (paper_mean, paper_p95) = albedo_error(&paper, &world.truth, &card);
    let (shadowed_mean, shadowed_p95) = albedo_error(&shadowed, &world.truth, &card);
    let (relit, truth_relit, choice_b) =
        stages.run("relight", "relighting under the studio, with its shadows", || {
            relight(&world, &solution, (&validation, count))
        })?;
    let views = stages.run(
        "render",
        "camera views: raw capture, the paper's, with visibility, ground truth",
        || {
            let frames =
                Frames { captured: &captured, paper: &paper.albedo, relit: &relit, truth: &truth_relit };
            views(&world, &frames, choice_b.irradiance.as_ref())
        },
    )?;
    stages.run("write", "writing", || -> Result<()> {
        write_images(out, &outputs, &world, &solution, [&captured, &relit, &views.panel])?;
        write_session(out, &outputs, &world, &captured)
    })?;
    let errors = Errors {
        mean: mean_error,
        p95: p95_error,
        paper: (paper_mean, paper_p95),
        shadowed: (shadowed_mean, shadowed_p95),
        view: views.view_error,
    };
    let mut report =
        report(&world, &solution, (&choice_a, &choice_b), &errors, views.raw_gain, stages.finish());
    report.ball_capture = Some(ball_capture);
    outputs.write_json(&out.join("report.json"), &report)?;
    outputs.commit()?;
    let methods = (choice_a.chosen.method.label(), choice_b.chosen.method.label());
    let total = report.timings_ms.get("total").unwrap_or(0.0);
    let summary = summary(out, &ball_capture, (&methods.0, &methods.1), &errors, (solution.scale, total));
    Ok(crate::report::print(&summary)?)
}

/// The demo's lines for stdout: what it wrote and how close each stage came to its truth.
fn summary(
    out: &Path,
    ball: &bracket::BallCapture,
    (method_a, method_b): (&str, &str),
    errors: &Errors,
    (scale, total_ms): (f32, f64),
) -> String {
    let lines = [
        format!("relume demo: wrote {}/", out.display()),
        format!(
            "  the mirror ball shot at {} exposures {} stops apart and merged with a recovered response: {:.2}% mean error, {} pixels clipped in every shot",
            ball.photos,
            ball.stops_apart,
            100.0 * ball.merge_error,
            ball.clipped_pixels
        ),
        format!(
            "  delit from a mirror ball with {method_a}: albedo error {:.2}% mean, {:.2}% p95 with shadows and interreflection ({:.2}% and {:.2}% with shadows only, {:.2}% and {:.2}% with neither); exposure {:.3} recovered as {:.3}",
            100.0 * errors.mean,
            100.0 * errors.p95,
            100.0 * errors.shadowed.0,
            100.0 * errors.shadowed.1,
            100.0 * errors.paper.0,
            100.0 * errors.paper.1,
            EXPOSURE,
            1.0 / scale
        ),
        format!(
            "  relit under the studio with {method_b}: view error {:.2}% mean against the ground truth",
            100.0 * errors.view
        ),
        format!(
            "  panel.png: raw capture | relit without visibility | with it | ground truth; asset.glb, the relightable sphere; report.json; session/ for the README's walkthrough; {total_ms:.0} ms in all"
        ),
    ];
    lines.join("\n")
}

/// What the demo measured against its own truth.
struct Errors {
    mean: f64,
    p95: f64,
    /// The same without visibility: the paper's model.
    paper: (f64, f64),
    /// The same with shadows but no interreflection.
    shadowed: (f64, f64),
    view: f64,
}

/// A scaled copy of an image.
fn scaled(image: &HdrImage, s: f32) -> HdrImage {
    let mut out = image.clone();
    out.scale([s; 3]);
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_noise_has_zero_mean_and_unit_deviation() {
        let n = 30_000;
        let values: Vec<f32> = (0..n).map(|i| super::noise(i, i % 3)).collect();
        let mean = values.iter().sum::<f32>() / n as f32;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / n as f32;
        assert!(mean.abs() < 0.02 && (var.sqrt() - 1.0).abs() < 0.03, "{mean} {var}");
    }

    #[test]
    fn the_sky_is_brightest_toward_the_sun_and_bluer_overhead_than_at_the_horizon() {
        let sky = super::scene::sky(256);
        let g = relume_probe::Geometry::new(relume_probe::Mapping::LatLong, 256, 128).unwrap();
        let sun = super::scene::sun_direction();
        let (sx, sy) = g.pixel_of(sun);
        let at_sun = sky.get(sx, sy);
        let zenith = sky.get(0, 0);
        let horizon = sky.get(((sx + 128) % 256).min(255), 63);
        assert!(at_sun[1] > 100.0 * zenith[1], "{at_sun:?} vs {zenith:?}");
        assert!(zenith[2] / zenith[0] > horizon[2] / horizon[0], "{zenith:?} vs {horizon:?}");
    }
}
