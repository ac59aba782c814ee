//! `relume delight`: the diffuse map from a mesh, its captured radiance texture and a probe.

use anyhow::{Result, bail};
use relume_albedo::{
    AboveOne, Calibration, Captured, Counts, Fill, Indirect, KeepIrradiance, Solution, SolveOptions,
    TexelStatus,
};
use relume_probe::io::WriteOptions;
use relume_probe::{HdrImage, color::Tonemap};
use relume_raster::{Mesh, Positions};
use serde::Serialize;
use std::path::{Path, PathBuf};

use crate::args::{DelightArgs, InterreflectionArg, VisibilityArg};
use crate::inputs::{self, BadPixelPolicy, LoadedProbe, ProbePixels, Texture};
use crate::lighting::{self, Selection};
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::report::{MethodReport, show_warnings};
use crate::stages::{Stages, Timings};
use crate::visibility::{self, CapturedLight, InterreflectionReport, Shadows, VisibilityReport};

/// Everything `delight` reads.
struct Inputs {
    mesh: Mesh,
    texture: Texture,
    emission: Option<HdrImage>,
    mask: Option<Vec<bool>>,
    probe: LoadedProbe,
}

/// A scoped thread's result; a panic in it goes on in the caller.
fn joined<T>(handle: std::thread::ScopedJoinHandle<'_, T>) -> T {
    handle.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

/// Reads the mesh, texture and probe side by side, then the emission and mask. Errors are
/// reported in the order the reads would have run one after another, so that a message does
/// not depend on timing.
fn read_inputs(args: &DelightArgs) -> Result<Inputs> {
    let gain = args.units.gain();
    let (mesh, texture, probe) = std::thread::scope(|scope| {
        let mesh = scope.spawn(|| inputs::mesh(&args.mesh, &args.mesh_input));
        let probe = scope
            .spawn(|| inputs::probe(&args.probe, &args.probe_input, &args.images, BadPixelPolicy::Refuse));
        let texture = inputs::texture(
            &args.radiance,
            (&args.images, &inputs::load_options(&args.mesh_input)),
            gain,
            args.units.clip_level(),
        );
        (joined(mesh), texture, joined(probe))
    });
    let (mesh, texture) = (mesh?, texture?);
    let size = (texture.image.width(), texture.image.height());
    if size.0 < 2 || size.1 < 2 {
        bail!("{}: a {}x{} texture is too small to solve", args.radiance.display(), size.0, size.1);
    }
    let emission = args
        .emission
        .as_ref()
        .map(|p| inputs::texture_of_size(p, &args.images, gain, size, "emission").map(|t| t.image))
        .transpose()?;
    let mask = args.reference_mask.as_ref().map(|p| inputs::mask(p, &args.images, size)).transpose()?;
    Ok(Inputs { mesh, texture, emission, mask, probe: probe? })
}

/// Solves for the albedo, then fills and grows it.
fn solve(
    args: &DelightArgs,
    inputs: &Inputs,
    raster: relume_raster::UvRaster,
    (selection, shadows, thrown): (&Selection, Option<&Shadows>, Option<&CapturedLight>),
) -> Result<Solution> {
    let captured = Captured {
        radiance: &inputs.texture.image,
        emission: inputs.emission.as_ref(),
        clipped: inputs.texture.clipped.as_deref(),
    };
    let options = SolveOptions {
        floor: args.irradiance_floor,
        above_one: if args.clamp { AboveOne::Clamp } else { AboveOne::Flag },
        calibration: match (args.reference_albedo, &inputs.mask) {
            (Some(value), Some(mask)) => Some(Calibration { value, mask }),
            _ => None,
        },
        blocked: shadows.map(|s| s.visibility.blocked.as_slice()),
        indirect: thrown.map(|t| Indirect { light: &t.light, untrusted: &t.untrusted }),
        // The report of the captured light compares it with the total.
        irradiance: if thrown.is_some() { KeepIrradiance::Keep } else { KeepIrradiance::Discard },
    };
    let probe = &inputs.probe.probe;
    relume_albedo::solve(raster, &captured, selection.irradiance.as_ref(), probe, &options).map_err(|e| {
        // The library knows the mask only as a mask; the file is the CLI's.
        match (e.kind(), &args.reference_mask) {
            (relume_probe::ErrorKind::NoReference, Some(path)) => e.about(path.display()).into(),
            _ => e.into(),
        }
    })
}

/// The light the mesh throws on itself from the captured texture, unless `--interreflection
/// off` or there is no visibility pass.
fn captured_light(
    args: &DelightArgs,
    inputs: &Inputs,
    raster: &relume_raster::UvRaster,
    shadows: Option<&Shadows>,
) -> Option<CapturedLight> {
    let shadows =
        shadows.filter(|_| args.interreflection.interreflection() == InterreflectionArg::Captured)?;
    let radiance = inputs.texture.image.pixels();
    Some(visibility::captured_light(
        shadows,
        (&inputs.mesh, raster),
        radiance,
        inputs.texture.clipped.as_deref(),
    ))
}

/// Plans the albedo, its PNG, the confidence map, the asset and the report.
fn plan(args: &DelightArgs) -> Result<Outputs> {
    if let Some(path) = args.glb.as_deref().filter(|p| !crate::outputs::is_glb(p)) {
        bail!("{}: --glb writes binary glTF; name a .glb file", path.display());
    }
    let mut planned = vec![(args.output.as_path(), Kind::Image)];
    planned.extend(args.png.as_deref().map(|p| (p, Kind::Image)));
    planned.extend(args.confidence.as_deref().map(|p| (p, Kind::Image)));
    planned.extend(args.glb.as_deref().map(|p| (p, Kind::Other)));
    planned.extend(args.report.report.as_deref().map(|p| (p, Kind::Other)));
    let mut inputs = vec![args.mesh.clone(), args.radiance.clone()];
    inputs.extend(args.emission.iter().chain(&args.reference_mask).cloned());
    inputs.extend(crate::inputs::probe_files(&args.probe, &args.probe_input)?);
    Outputs::plan(&planned, &inputs)
}

/// What delighting needs at its peak, from the headers of its inputs: the mesh, the decoded
/// images and probe, the probe's sources, and per texel the raster and the solve.
fn memory_estimate(args: &DelightArgs) -> Result<memory::Estimate> {
    let probe_files = crate::inputs::probe_files(&args.probe, &args.probe_input)?;
    let image_files = [Some(&args.radiance), args.emission.as_ref(), args.reference_mask.as_ref()];
    memory::refuse_oversized(image_files.into_iter().flatten().chain(&probe_files), args.images.max_pixels)?;
    let probe = memory::probe(&probe_files);
    let radiance = memory::TextureSize::of(&args.radiance, &crate::inputs::load_options(&args.mesh_input));
    radiance.refuse_oversized(args.images.max_pixels)?;
    let others = [args.emission.as_ref(), args.reference_mask.as_ref()];
    let images = radiance.cost() + others.into_iter().flatten().map(|p| memory::image(p)).sum();
    let texels = radiance.pixels();
    // The mesh, texture and probe are read side by side.
    let inputs = memory::mesh(&args.mesh) + probe + images;
    // Visibility and the captured light need the raster's positions.
    let shadows = match (args.visibility.visibility, args.interreflection.interreflection()) {
        (VisibilityArg::Off, _) => 0,
        (_, InterreflectionArg::Off) => memory::POSITION_PER_TEXEL + memory::VISIBILITY_PER_TEXEL,
        (_, InterreflectionArg::Captured) => {
            memory::POSITION_PER_TEXEL
                + memory::VISIBILITY_PER_TEXEL
                + memory::INTERREFLECTION_PER_TEXEL
                + memory::KEPT_IRRADIANCE_PER_TEXEL
        }
    };
    let per_texel = memory::RASTER_PER_TEXEL - memory::POSITION_PER_TEXEL + memory::SOLVE_PER_TEXEL + shadows;
    let advice =
        memory::advice(args.resources.limit(), inputs, per_texel + memory::IMAGE_PER_PIXEL, |side| {
            format!("a texture of {side}x{side} or less would fit (resize --radiance)")
        });
    Ok(memory::Estimate::new(inputs, per_texel * texels, format!("delighting {}", radiance.named()), advice))
}

/// The albedo, its PNG, the confidence map and the asset.
fn write(args: &DelightArgs, (solution, mesh): (&Solution, &Mesh), outputs: &Outputs) -> Result<()> {
    let options = WriteOptions {
        tonemap: Tonemap::Clamp,
        pixel_type: args.pixel_type.unwrap_or(crate::args::PixelTypeArg::Half).into(),
        ..Default::default()
    };
    outputs.write_image(&args.output, &solution.albedo, &options)?;
    if let Some(path) = &args.png {
        outputs.write_image(path, &solution.albedo, &options)?;
    }
    if let Some(path) = &args.confidence {
        let (w, h) = (solution.albedo.width(), solution.albedo.height());
        let image = HdrImage::new(w, h, solution.confidence.iter().map(|c| [*c; 3]).collect())?;
        outputs.write_image(path, &image, &options)?;
    }
    if let Some(path) = &args.glb {
        outputs.write_asset(path, &[(&args.mesh_input.page_name(), mesh, &solution.albedo)])?;
    }
    Ok(())
}

/// Albedo whose 99th percentile passes this is above 1 by more than a capture's noise can
/// explain: on Mitsuba's bake of a white Spot, noise alone puts 28% of texels above 1 and the
/// 99th percentile at 1.02.
const ABOVE_ONE_P99: f32 = 1.05;

/// A share of clipped texels past which the clipping rule, not the exposure, may be wrong.
const CLIPPED_SHARE: f64 = 0.2;

/// What the solve's counts say a user should know.
fn count_warnings(solution: &Solution, clamp: bool, no_fill: bool) -> Vec<String> {
    let c = &solution.counts;
    let percent = |n: usize| 100.0 * n as f64 / c.covered.max(1) as f64;
    let mut warnings = Vec::new();
    let p99 = solution.stats.p99.iter().fold(0.0f32, |m, v| m.max(*v));
    if p99 > ABOVE_ONE_P99 {
        warnings.push(format!(
            "the albedo's 99th percentile is {p99:.3}, above 1 by more than noise explains: no passive surface reflects more than it receives, so the --texture-exposure, --scale or --probe-scale is probably wrong ({} texels, {:.2}% of covered, above 1){}",
            c.albedo_above_one,
            percent(c.albedo_above_one),
            if clamp { "; clamped to 1" } else { " (--clamp clips them)" }
        ));
    }
    if c.covered > 0 && c.valid == 0 {
        warnings.push(format!(
            "no covered texel could be solved ({} under the irradiance floor, {} clipped, {} without a normal), so there is nothing to fill from and the albedo is black (--irradiance-floor, --clip-level)",
            c.below_floor, c.clipped, c.no_normal
        ));
    } else if c.covered > 0 && c.valid * 2 < c.covered {
        let rest = if no_fill { "black" } else { "filled from their neighbours" };
        warnings.push(format!(
            "only {:.1}% of covered texels could be solved; the rest are {rest}",
            percent(c.valid)
        ));
    }
    if c.clipped as f64 > CLIPPED_SHARE * c.covered as f64 {
        warnings.push(format!(
            "{} texels ({:.1}% of covered) have a channel at the clip level and were not solved: an over-exposed capture, or saturated colours (--clip-level off trusts them)",
            c.clipped,
            percent(c.clipped)
        ));
    } else if c.clipped > 0 {
        warnings.push(format!("{} texels clipped in the capture and were not solved", c.clipped));
    }
    if c.negative_radiance > 0 {
        warnings.push(format!(
            "{} channel values were negative after subtracting the emission and were clamped to 0",
            c.negative_radiance
        ));
    }
    if c.overlapping > 0 {
        warnings.push(format!(
            "{} texels are covered by overlapping UV islands; their albedo belongs to one of the surfaces",
            c.overlapping
        ));
    }
    if c.no_normal > 0 {
        warnings.push(format!("{} covered texels have no usable normal", c.no_normal));
    }
    warnings
}

/// Texel counts as the report gives them.
#[derive(Serialize)]
struct TexelCounts {
    covered: usize,
    valid: usize,
    below_floor: usize,
    clipped: usize,
    overlapping: usize,
    albedo_above_one: usize,
    no_normal: usize,
    negative_radiance: usize,
    filled: usize,
    gutter: usize,
}

impl From<Counts> for TexelCounts {
    fn from(c: Counts) -> Self {
        TexelCounts {
            covered: c.covered,
            valid: c.valid,
            below_floor: c.below_floor,
            clipped: c.clipped,
            overlapping: c.overlapping,
            albedo_above_one: c.albedo_above_one,
            no_normal: c.no_normal,
            negative_radiance: c.negative_radiance,
            filled: c.filled,
            gutter: c.gutter,
        }
    }
}

#[derive(Serialize)]
struct Floor {
    fraction: f32,
    e_over_pi: [f32; 3],
}

#[derive(Serialize)]
struct AlbedoStats {
    mean: [f32; 3],
    p01: [f32; 3],
    p99: [f32; 3],
}

#[derive(Serialize)]
struct RimShare {
    mean_share: f32,
}

/// The `--report` of `relume delight`.
#[derive(Serialize)]
struct DelightReport {
    mesh: String,
    radiance: String,
    probe: String,
    probe_pixels: ProbePixels,
    width: usize,
    height: usize,
    #[serde(flatten)]
    method: MethodReport,
    texels: TexelCounts,
    irradiance_floor: Floor,
    albedo: AlbedoStats,
    scale: f32,
    texture_gain: f32,
    mirror_ball_rim: Option<RimShare>,
    /// The mesh's own shadows, unless `--visibility off`.
    #[serde(skip_serializing_if = "Option::is_none")]
    visibility: Option<VisibilityReport>,
    /// The light the mesh throws on itself, unless `--interreflection off` or `--visibility off`.
    #[serde(skip_serializing_if = "Option::is_none")]
    interreflection: Option<InterreflectionReport>,
    memory: memory::MemoryReport,
    timings_ms: Timings,
    warnings: Vec<String>,
}

/// The mean share of valid texels' light from a mirror ball's rim.
fn rim_share(solution: &Solution) -> Option<RimShare> {
    let shares = solution.rim_share.as_ref()?;
    let valid: Vec<f32> = shares
        .iter()
        .zip(&solution.status)
        .filter(|(_, s)| **s == TexelStatus::Valid)
        .map(|(v, _)| *v)
        .collect();
    Some(RimShare { mean_share: valid.iter().sum::<f32>() / valid.len().max(1) as f32 })
}

fn report(
    args: &DelightArgs,
    (pixels, selection): (&ProbePixels, &Selection),
    (visibility, interreflection): (Option<VisibilityReport>, Option<InterreflectionReport>),
    solution: &Solution,
    (timings, memory): (Timings, memory::MemoryReport),
    warnings: Vec<String>,
) -> DelightReport {
    let s = &solution.stats;
    DelightReport {
        mesh: args.mesh.display().to_string(),
        radiance: args.radiance.display().to_string(),
        probe: args.probe.display().to_string(),
        probe_pixels: pixels.clone(),
        width: solution.albedo.width(),
        height: solution.albedo.height(),
        method: MethodReport::new(selection, args.method.tolerance),
        texels: solution.counts.into(),
        irradiance_floor: Floor { fraction: args.irradiance_floor, e_over_pi: solution.floor },
        albedo: AlbedoStats { mean: s.mean, p01: s.p01, p99: s.p99 },
        scale: solution.scale,
        texture_gain: args.units.gain(),
        mirror_ball_rim: rim_share(solution),
        visibility,
        interreflection,
        memory,
        timings_ms: timings,
        warnings,
    }
}

/// The mesh's own shadows that `--visibility` asks for, over `raster`.
fn own_shadows(
    args: &DelightArgs,
    inputs: &Inputs,
    raster: &relume_raster::UvRaster,
) -> Result<Option<Shadows>> {
    let file = (args.mesh.as_path(), &args.mesh_input);
    let (pass, tolerance) = (args.visibility.visibility, args.method.tolerance);
    visibility::shadows(pass, &inputs.mesh, file, raster, &inputs.probe.probe, tolerance)
}

/// `relume delight`
pub fn run(args: &DelightArgs) -> Result<()> {
    let outputs = plan(args)?;
    let estimate = memory_estimate(args)?;
    estimate.check(args.resources.limit())?;
    let stages = Stages::new(8);
    let inputs = stages.run("load", "loading", || read_inputs(args))?;
    let texture_hdr = inputs.texture.hdr;
    let size = (inputs.texture.image.width(), inputs.texture.image.height());
    // Only the mesh's own shadows and light need the texels' positions.
    let positions = match args.visibility.visibility {
        VisibilityArg::Off => Positions::Skip,
        VisibilityArg::On | VisibilityArg::Auto => Positions::Keep,
    };
    let mut raster = stages.run("raster", "rasterising", || {
        inputs::raster(&inputs.mesh, &args.mesh, &args.mesh_input, size, (0, positions))
    })?;
    let probe = &inputs.probe.probe;
    let selection = stages.run("prefilter", "prefiltering", || {
        lighting::select_for_texels(probe, &args.method, &raster, &args.mesh)
    })?;
    let shadows =
        stages.run("visibility", "tracing the mesh's own shadows", || own_shadows(args, &inputs, &raster))?;
    let thrown = stages.run("interreflection", "gathering the light the mesh throws on itself", || {
        captured_light(args, &inputs, &raster, shadows.as_ref())
    });
    // Visibility and the captured light are done with the positions.
    drop(std::mem::take(&mut raster.position));
    let raster_warnings = inputs::raster_warnings(&raster, &args.mesh_input);
    // The solve takes the raster: its normals become the albedo and its coverage the
    // confidence, in place.
    let mut solution = stages.run("solve", "solving", || {
        solve(args, &inputs, raster, (&selection, shadows.as_ref(), thrown.as_ref()))
    })?;
    // The capture is solved: its texture goes before the fill and the write allocate.
    drop(inputs.texture);
    let interreflection = thrown
        .as_ref()
        .zip(solution.irradiance.as_deref())
        .map(|(t, total)| visibility::captured_report(t, (total, solution.scale)));
    stages.run("fill", "filling", || {
        relume_albedo::fill(&mut solution, if args.no_fill { Fill::Black } else { Fill::PushPull });
        relume_albedo::dilate_gutter(&mut solution, args.gutter.gutter);
    });
    stages.run("write", "writing", || write(args, (&solution, &inputs.mesh), &outputs))?;
    let timings = stages.finish();
    let mut warnings = inputs::probe_warnings(&inputs.probe);
    warnings.extend(unused_flags(args, texture_hdr));
    warnings.extend(selection.warnings.iter().cloned());
    warnings.extend(raster_warnings);
    warnings.extend(count_warnings(&solution, args.clamp, args.no_fill));
    warnings.extend(inputs::mesh_warnings(&inputs.mesh, &args.mesh));
    warnings.extend(shadows.iter().flat_map(|s| visibility::warnings(&s.report, &args.mesh_input)));
    show_warnings(&warnings);
    if let Some(s) = &shadows {
        say!("relume: visibility: {}", s.report.verdict);
    }
    if let Some(r) = &interreflection {
        say!("relume: interreflection: {}", r.verdict);
    }
    print_summary(args, &selection, &solution);
    if let Some(path) = &args.report.report {
        let memory = memory::MemoryReport::now(estimate.bytes, args.resources.limit());
        let visibility = shadows.map(|s| s.report);
        let report = report(
            args,
            (&inputs.probe.pixels, &selection),
            (visibility, interreflection),
            &solution,
            (timings, memory),
            warnings,
        );
        outputs.write_json(path, &report)?;
    }
    outputs.commit()
}

/// The typed flags that changed nothing: a method's settings it does not read, a clip level
/// for an HDR capture (`texture_hdr`), which has no codes, and the output flags no output takes.
fn unused_flags(args: &DelightArgs, texture_hdr: bool) -> Vec<String> {
    let mut warnings: Vec<String> = lighting::unused_settings(&args.method, &[]).into_iter().collect();
    let captured = args.interreflection.interreflection == Some(InterreflectionArg::Captured);
    let interreflection = captured.then_some("--interreflection captured");
    warnings.extend(visibility::unused_without_pass(args.visibility.visibility, interreflection));
    if args.units.clip_level.is_some() && texture_hdr {
        warnings.push(format!(
            "--clip-level is not used: {} is HDR, whose texels have no 8-bit code to clip at",
            args.radiance.display()
        ));
    }
    let images: Vec<&Path> = [Some(&args.output), args.png.as_ref(), args.confidence.as_ref()]
        .into_iter()
        .flatten()
        .map(PathBuf::as_path)
        .collect();
    warnings.extend(crate::outputs::unused_output_flags(&images, None, args.pixel_type));
    warnings
}

/// The one line that says what the run did.
fn print_summary(args: &DelightArgs, selection: &Selection, solution: &Solution) {
    let c = solution.counts;
    let m = solution.stats.mean;
    let calibrated = if solution.scale != 1.0 {
        format!(", calibration scale {:.4}", solution.scale)
    } else {
        String::new()
    };
    say!(
        "relume: {} ({}); {} of {} texels valid, {} filled; albedo mean {:.3} {:.3} {:.3}{calibrated} -> {}",
        selection.method.label(),
        crate::report::error_phrase(selection),
        c.valid,
        c.covered,
        c.filled,
        m[0],
        m[1],
        m[2],
        args.output.display()
    );
}
