//! `relume relight`: a diffuse map relit in texture space under a new probe.

use anyhow::Result;
use relume_probe::io::{self, WriteOptions};
use serde::Serialize;

use crate::args::RelightArgs;
use crate::inputs::{self, BadPixelPolicy, ProbePixels};
use crate::lighting;
use crate::outputs;
use crate::report::{MethodReport, show_warnings, write_json};
use crate::stages::{Stages, Timings};
use crate::values::ClipLevel;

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
    timings_ms: Timings,
    warnings: Vec<String>,
}

/// The relit texture and its preview.
fn write(args: &RelightArgs, relit: &relume_probe::HdrImage) -> Result<()> {
    io::write_image(
        &args.output,
        relit,
        &WriteOptions { pixel_type: args.pixel_type.into(), ..Default::default() },
    )?;
    if let Some(path) = &args.png {
        let p = &args.preview;
        io::write_image(
            path,
            relit,
            &WriteOptions { exposure: p.exposure, tonemap: p.tonemap.into(), ..Default::default() },
        )?;
    }
    Ok(())
}

/// `relume relight`
pub fn run(args: &RelightArgs) -> Result<()> {
    let stages = Stages::new(5);
    let (mesh, albedo, emission, probe) = stages.run("load", "loading", || -> Result<_> {
        let mesh = inputs::mesh(&args.mesh, &args.mesh_input)?;
        let albedo = inputs::texture(&args.albedo, &args.images, 1.0, ClipLevel(None))?.image;
        let size = (albedo.width(), albedo.height());
        let emission = args
            .emission
            .as_ref()
            .map(|p| inputs::texture_of_size(p, &args.images, 1.0, size, "emission").map(|t| t.image))
            .transpose()?;
        let l = &args.lighting;
        let probe = inputs::probe(&l.probe, &l.probe_input, &args.images, BadPixelPolicy::Refuse)?;
        Ok((mesh, albedo, emission, probe))
    })?;
    let mut inputs = vec![args.mesh.clone(), args.albedo.clone()];
    inputs.extend(args.emission.iter().cloned());
    inputs.extend(probe.files.iter().cloned());
    let planned = [Some(&args.output), args.png.as_ref(), args.report.report.as_ref()];
    outputs::refuse_overwrite(
        &planned.into_iter().flatten().map(|p| p.as_path()).collect::<Vec<_>>(),
        &inputs,
    )?;
    let size = (albedo.width(), albedo.height());
    let raster = stages
        .run("raster", "rasterising", || inputs::raster(&mesh, &args.mesh, &args.mesh_input, size, 0))?;
    let selection = stages.run("prefilter", "prefiltering", || {
        lighting::select_for_texels(&probe.probe, &args.lighting.method, &raster, &args.mesh)
    })?;
    let relit = stages.run("relight", "relighting", || {
        let irradiance = selection.irradiance.as_ref();
        relume_render::relight_texture(&raster, &albedo, emission.as_ref(), irradiance, args.gutter.gutter)
    })?;
    stages.run("write", "writing", || write(args, &relit))?;
    let mut warnings = inputs::probe_warnings(&probe);
    warnings.extend(selection.warnings.iter().cloned());
    warnings.extend(inputs::raster_warnings(&raster, &args.mesh_input));
    warnings.extend(inputs::mesh_warnings(&mesh, &args.mesh));
    show_warnings(&warnings);
    eprintln!(
        "relume: relit {}x{} under {} with {} (estimated max relative error {:.4}) -> {}",
        size.0,
        size.1,
        args.lighting.probe.display(),
        selection.method.label(),
        selection.error.stats.rel_max,
        args.output.display()
    );
    let report = RelightReport {
        mesh: args.mesh.display().to_string(),
        albedo: args.albedo.display().to_string(),
        probe: args.lighting.probe.display().to_string(),
        probe_pixels: probe.pixels.clone(),
        width: size.0,
        height: size.1,
        texels_covered: raster.stats.texels_covered + raster.stats.texels_partial,
        method: MethodReport::new(&selection, args.lighting.method.tolerance),
        timings_ms: stages.finish(),
        warnings,
    };
    if let Some(path) = &args.report.report {
        write_json(path, &report)?;
    }
    Ok(())
}
