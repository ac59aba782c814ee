//! `relume relight`: a diffuse map relit in texture space under a new probe.

use anyhow::{Result, bail};
use relume_probe::HdrImage;
use relume_probe::io::WriteOptions;
use relume_raster::{Mesh, Positions};
use serde::Serialize;
use std::path::{Path, PathBuf};

use crate::args::RelightArgs;
use crate::inputs::{self, BadPixelPolicy, LoadedProbe, ProbePixels};
use crate::lighting;
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::preview;
use crate::report::{MethodReport, is_png, show_warnings};
use crate::stages::{Stages, Timings};
use crate::values::ClipLevel;
use crate::visibility::{self, InterreflectionReport, VisibilityReport};

/// The `--report` of `relume relight`.
#[derive(Serialize)]
struct RelightReport {
    mesh: String,
    albedo: String,
    probe: String,
    probe_pixels: ProbePixels,
    width: usize,
    height: usize,
    texels_covered: usize,
    #[serde(flatten)]
    method: MethodReport,
    /// The exposure of the PNG preview, in stops, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    preview_exposure: Option<f32>,
    /// The mesh's own shadows under the new probe, unless `--visibility off`.
    #[serde(skip_serializing_if = "Option::is_none")]
    visibility: Option<VisibilityReport>,
    /// The bounces of the mesh's own light, unless `--bounces 0` or `--visibility off`.
    #[serde(skip_serializing_if = "Option::is_none")]
    interreflection: Option<InterreflectionReport>,
    memory: memory::MemoryReport,
    timings_ms: Timings,
    warnings: Vec<String>,
}

/// Plans the relit texture, its preview and the report.
fn plan(args: &RelightArgs) -> Result<Outputs> {
    let mut planned = vec![(args.output.as_path(), Kind::Image)];
    planned.extend(args.png.as_deref().map(|p| (p, Kind::Image)));
    planned.extend(args.report.report.as_deref().map(|p| (p, Kind::Other)));
    let mut inputs = vec![args.mesh.clone(), args.albedo().to_path_buf()];
    inputs.extend(args.emission.iter().cloned());
    let l = &args.lighting;
    inputs.extend(inputs::probe_files(&l.probe, &l.probe_input)?);
    Outputs::plan(&planned, &inputs)
}

/// What relighting needs at its peak: the mesh, the decoded albedo, emission and probe, the
/// probe's sources, and per texel the raster and the relit texture.
fn memory_estimate(args: &RelightArgs) -> Result<memory::Estimate> {
    let l = &args.lighting;
    let probe_files = inputs::probe_files(&l.probe, &l.probe_input)?;
    let image_files = [Some(args.albedo()), args.emission.as_deref()];
    memory::refuse_oversized(
        image_files.into_iter().flatten().chain(probe_files.iter().map(std::path::PathBuf::as_path)),
        args.images.max_pixels,
    )?;
    let probe = memory::probe(&probe_files);
    let albedo = memory::TextureSize::of(args.albedo(), &crate::inputs::load_options(&args.mesh_input));
    albedo.refuse_oversized(args.images.max_pixels)?;
    let images = albedo.cost() + args.emission.as_deref().map(memory::image).unwrap_or_default();
    let texels = albedo.pixels();
    let inputs = memory::mesh(&args.mesh) + probe + images;
    let shadows = match (args.visibility.visibility, args.bounces.bounces()) {
        (crate::args::VisibilityArg::Off, _) => 0,
        (_, relume_visibility::Bounces::Fixed(0)) => memory::VISIBILITY_PER_TEXEL,
        _ => memory::VISIBILITY_PER_TEXEL + memory::BOUNCES_PER_TEXEL,
    };
    let per_texel = memory::RASTER_PER_TEXEL + memory::RELIGHT_PER_TEXEL + shadows;
    let advice =
        memory::advice(args.resources.limit(), inputs, per_texel + memory::IMAGE_PER_PIXEL, |side| {
            format!("a texture of {side}x{side} or less would fit (resize --albedo)")
        });
    Ok(memory::Estimate::new(inputs, per_texel * texels, format!("relighting {}", albedo.named()), advice))
}

/// The relit texture and its preview. A PNG output is a preview too, with the preview's
/// exposure and tone curve: radiance has no 8-bit encoding of its own.
fn write(args: &RelightArgs, relit: &relume_probe::HdrImage, exposure: f32, outputs: &Outputs) -> Result<()> {
    let preview = WriteOptions { exposure, tonemap: args.preview.tonemap().into(), ..Default::default() };
    let linear =
        WriteOptions { pixel_type: args.pixel_type.unwrap_or_default().into(), ..Default::default() };
    outputs.write_image(&args.output, relit, if is_png(&args.output) { &preview } else { &linear })?;
    if let Some(path) = &args.png {
        outputs.write_image(path, relit, &preview)?;
    }
    Ok(())
}

/// The mesh, the albedo, the optional emission and the probe.
fn load(args: &RelightArgs) -> Result<(Mesh, HdrImage, Option<HdrImage>, LoadedProbe)> {
    let mesh = inputs::mesh(&args.mesh, &args.mesh_input)?;
    let albedo = inputs::texture(
        args.albedo(),
        (&args.images, &inputs::load_options(&args.mesh_input)),
        1.0,
        ClipLevel(None),
    )?
    .image;
    let size = (albedo.width(), albedo.height());
    let emission = args
        .emission
        .as_ref()
        .map(|p| inputs::texture_of_size(p, &args.images, 1.0, size, "emission").map(|t| t.image))
        .transpose()?;
    let l = &args.lighting;
    let probe = inputs::probe(&l.probe, &l.probe_input, &args.images, BadPixelPolicy::Refuse)?;
    Ok((mesh, albedo, emission, probe))
}

/// The typed flags that changed nothing: a method's settings it does not read, and the
/// output flags no output takes.
fn unused_flags(args: &RelightArgs) -> Vec<String> {
    let mut warnings: Vec<String> =
        crate::lighting::unused_settings(&args.lighting.method, &[]).into_iter().collect();
    warnings.extend(visibility::bounces_unused(args.visibility.visibility, &args.bounces));
    let images: Vec<&Path> =
        [Some(&args.output), args.png.as_ref()].into_iter().flatten().map(PathBuf::as_path).collect();
    warnings.extend(crate::outputs::unused_output_flags(&images, Some(&args.preview), args.pixel_type));
    warnings
}

/// `relume relight`
pub fn run(args: &RelightArgs) -> Result<()> {
    if args.albedo.is_none() && inputs::mesh_format(&args.mesh) != Some(inputs::MeshFormat::Gltf) {
        bail!(
            "{}: give --albedo, the diffuse map to relight; only a glTF carries its own",
            args.mesh.display()
        );
    }
    let outputs = plan(args)?;
    let estimate = memory_estimate(args)?;
    estimate.check(args.resources.limit())?;
    let stages = Stages::new(6);
    let (mesh, albedo, emission, probe) = stages.run("load", "loading", || load(args))?;
    let size = (albedo.width(), albedo.height());
    let raster = stages.run("raster", "rasterising", || {
        inputs::raster(&mesh, &args.mesh, &args.mesh_input, size, (0, Positions::Keep))
    })?;
    let selection = stages.run("prefilter", "prefiltering", || {
        lighting::select_for_texels(&probe.probe, &args.lighting.method, &raster, &args.mesh)
    })?;
    let shadows = stages.run("visibility", "tracing the mesh's own shadows", || {
        visibility::shadows(
            args.visibility.visibility,
            &mesh,
            (&args.mesh, &args.mesh_input),
            &raster,
            &probe.probe,
            args.lighting.method.tolerance,
        )
    })?;
    let (relit, interreflection) = stages.run("relight", "relighting", || {
        let light = (selection.irradiance.as_ref(), shadows.as_ref());
        let textures = (&albedo, emission.as_ref());
        visibility::relit((&mesh, &raster), textures, light, (args.bounces.bounces(), args.gutter.gutter))
    })?;
    let exposure = preview::stops(args.preview.exposure(), &relit);
    stages.run("write", "writing", || write(args, &relit, exposure, &outputs))?;
    let mut warnings = inputs::probe_warnings(&probe);
    warnings.extend(unused_flags(args));
    warnings.extend(selection.warnings.iter().cloned());
    warnings.extend(inputs::raster_warnings(&raster, &args.mesh_input));
    warnings.extend(inputs::mesh_warnings(&mesh, &args.mesh));
    warnings.extend(inputs::albedo_warnings(&albedo, args.albedo()));
    warnings.extend(shadows.iter().flat_map(|s| visibility::warnings(&s.report, &args.mesh_input)));
    show_warnings(&warnings);
    if let Some(s) = &shadows {
        say!("relume: visibility: {}", s.report.verdict);
    }
    if let Some(r) = &interreflection {
        say!("relume: interreflection: {}", r.verdict);
    }
    say!(
        "relume: relit {}x{} under {} with {} ({}) -> {}",
        size.0,
        size.1,
        args.lighting.probe.display(),
        selection.method.label(),
        crate::report::error_phrase(&selection),
        args.output.display()
    );
    let report = RelightReport {
        mesh: args.mesh.display().to_string(),
        albedo: args.albedo().display().to_string(),
        probe: args.lighting.probe.display().to_string(),
        probe_pixels: probe.pixels.clone(),
        width: size.0,
        height: size.1,
        texels_covered: raster.stats.texels_covered + raster.stats.texels_partial,
        method: MethodReport::new(&selection, args.lighting.method.tolerance),
        preview_exposure: (args.png.is_some() || is_png(&args.output)).then_some(exposure),
        visibility: shadows.map(|s| s.report),
        interreflection,
        memory: memory::MemoryReport::now(estimate.bytes, args.resources.limit()),
        timings_ms: stages.finish(),
        warnings,
    };
    if let Some(path) = &args.report.report {
        outputs.write_json(path, &report)?;
    }
    outputs.commit()
}
