//! `relume visibility`: where a mesh shades itself, as maps: each texel's class, ambient
//! occlusion and bent normal, and the report.

use std::path::{Path, PathBuf};

use anyhow::Result;
use relume_probe::io::WriteOptions;
use relume_probe::{HdrImage, color::Tonemap};
use relume_raster::{Positions, UvRaster};
use relume_visibility::{AmbientMaps, Class, Lights, Mode, ambient_maps};
use serde::Serialize;

use crate::args::VisibilityArgs;
use crate::inputs::{self, BadPixelPolicy};
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::report::show_warnings;
use crate::stages::{Stages, Timings};
use crate::visibility::{self, VisibilityReport};

/// The files `relume visibility` writes into its folder.
const FILES: [(&str, Kind); 4] = [
    ("visibility_class.png", Kind::Image),
    ("ambient_occlusion.exr", Kind::Image),
    ("bent_normal.exr", Kind::Image),
    ("report.json", Kind::Other),
];

/// The colours of `visibility_class.png`: open grey, horizon blue, traced orange.
const CLASS_COLOURS: [[f32; 3]; 3] = [[0.25, 0.25, 0.25], [0.2, 0.45, 0.9], [0.95, 0.55, 0.1]];

/// The ambient maps in the report.
#[derive(Serialize)]
struct AmbientReport {
    rays: u64,
    mean_occlusion: f64,
}

/// The `report.json` of `relume visibility`.
#[derive(Serialize)]
struct Report {
    mesh: String,
    probe: Option<String>,
    width: usize,
    height: usize,
    visibility: VisibilityReport,
    ambient: AmbientReport,
    memory: memory::MemoryReport,
    timings_ms: Timings,
    warnings: Vec<String>,
}

/// Plans the maps and the report in `args.output`.
fn plan(args: &VisibilityArgs) -> Result<Outputs> {
    let files: Vec<PathBuf> = FILES.iter().map(|(f, _)| args.output.join(f)).collect();
    let planned: Vec<(&Path, Kind)> = files.iter().zip(FILES).map(|(p, (_, k))| (p.as_path(), k)).collect();
    let mut inputs = vec![args.mesh.clone()];
    if let Some(p) = &args.probe {
        inputs.extend(inputs::probe_files(p, &args.probe_input)?);
    }
    Outputs::plan_in(&planned, &inputs, &[&args.output])
}

/// What the pass needs at its peak: the mesh and the raster, the visibility pass and the maps.
fn memory_estimate(args: &VisibilityArgs) -> Result<memory::Estimate> {
    let (w, h) = args.size.square_or_exact();
    let probe = match &args.probe {
        Some(p) => {
            let files = inputs::probe_files(p, &args.probe_input)?;
            memory::refuse_oversized(&files, args.images.max_pixels)?;
            memory::probe(&files)
        }
        None => memory::Cost::default(),
    };
    let mesh = memory::MeshSize::of(&args.mesh);
    let inputs = mesh.cost() + mesh.occluders_of(&args.input) + probe;
    let per_texel =
        memory::RASTER_PER_TEXEL + memory::GUTTER_PER_TEXEL + memory::VISIBILITY_PER_TEXEL + 16 + 12;
    let advice = memory::advice(args.resources.limit(), inputs, per_texel, |side| {
        format!("a smaller --size would fit ({side} or less)")
    });
    Ok(memory::Estimate::new(
        inputs,
        per_texel * (w * h) as u64,
        format!("tracing {} into {w}x{h} texels", args.mesh.display()),
        advice,
    ))
}

/// An image from per-texel values, grown `gutter` texels beyond the islands.
fn map(r: &UvRaster, gutter: usize, f: impl Fn(usize) -> [f32; 3]) -> Result<HdrImage> {
    let mut values: Vec<[f32; 3]> = (0..r.texels()).map(f).collect();
    let mut filled: Vec<bool> = (0..r.texels()).map(|i| r.is_covered(i)).collect();
    relume_raster::dilate(
        &mut values,
        &mut filled,
        r.width,
        r.height,
        gutter,
        relume_raster::dilate::mean_rgb,
    );
    Ok(HdrImage::new(r.width, r.height, values)?)
}

/// The three maps into their planned files.
fn write_maps(
    args: &VisibilityArgs,
    r: &UvRaster,
    classes: &[Class],
    ambient: &AmbientMaps,
    outputs: &Outputs,
) -> Result<()> {
    let out = &args.output;
    let colour = |i: usize| match classes[i] {
        Class::Empty => [0.0; 3],
        Class::Open => CLASS_COLOURS[0],
        Class::Horizon => CLASS_COLOURS[1],
        Class::Traced => CLASS_COLOURS[2],
    };
    let png = WriteOptions { tonemap: Tonemap::Clamp, ..WriteOptions::default() };
    outputs.write_image(&out.join("visibility_class.png"), &map(r, 0, colour)?, &png)?;
    let g = args.gutter.gutter;
    let exr = WriteOptions::default();
    outputs.write_image(
        &out.join("ambient_occlusion.exr"),
        &map(r, g, |i| [ambient.occlusion[i]; 3])?,
        &exr,
    )?;
    let mut bent = map(r, g, |i| ambient.bent_normal[i])?;
    // The gutter averages neighbours: unit again.
    for p in bent.pixels_mut() {
        *p = glam::Vec3::from(*p).normalize_or_zero().to_array();
    }
    outputs.write_image(&out.join("bent_normal.exr"), &bent, &exr)?;
    Ok(())
}

/// A warning for probe flags typed without `--probe`: they read a probe, and there is none.
fn probe_flags_unused(args: &VisibilityArgs) -> Option<String> {
    let flags = crate::report::flags_are(&args.probe_flags).filter(|_| args.probe.is_none())?;
    Some(format!("{flags} not used: no --probe is given, and the pass classifies under a white sky"))
}

/// `relume visibility`
pub fn run(args: &VisibilityArgs) -> Result<()> {
    let outputs = plan(args)?;
    let estimate = memory_estimate(args)?;
    estimate.check(args.resources.limit())?;
    let stages = Stages::new(5);
    let mesh = stages.run("load", "loading", || inputs::mesh(&args.mesh, &args.input))?;
    let probe = stages.run("probe", "loading the probe", || {
        args.probe
            .as_ref()
            .map(|p| inputs::probe(p, &args.probe_input, &args.images, BadPixelPolicy::Refuse))
            .transpose()
    })?;
    let size = args.size.square_or_exact();
    let raster = stages.run("raster", "rasterising", || {
        inputs::raster(&mesh, &args.mesh, &args.input, size, (0, Positions::Keep))
    })?;
    let (shadows, ambient) = stages.run("visibility", "tracing", || -> Result<_> {
        let lights = match &probe {
            Some(p) => Lights::from_probe(&p.probe)?,
            None => Lights::uniform()?,
        };
        let occluders = visibility::occluders(&mesh, (&args.mesh, &args.input))?;
        let shadows =
            visibility::pass(occluders, (&mesh, &raster), &lights, Mode::Auto { tolerance: args.tolerance });
        let maps = ambient_maps(&shadows.occluders, &raster, &Lights::uniform()?);
        Ok((shadows, maps))
    })?;
    stages.run("write", "writing", || {
        write_maps(args, &raster, &shadows.visibility.class, &ambient, &outputs)
    })?;
    let mut warnings = inputs::mesh_warnings(&mesh, &args.mesh);
    warnings.extend(inputs::raster_warnings(&raster, &args.input));
    warnings.extend(visibility::warnings(&shadows.report, &args.input));
    warnings.extend(probe_flags_unused(args));
    let covered: Vec<f32> =
        (0..raster.texels()).filter(|&i| raster.is_covered(i)).map(|i| ambient.occlusion[i]).collect();
    let mean_occlusion = covered.iter().map(|v| *v as f64).sum::<f64>() / covered.len().max(1) as f64;
    let verdict = shadows.report.verdict.clone();
    let report = Report {
        mesh: args.mesh.display().to_string(),
        probe: args.probe.as_ref().map(|p| p.display().to_string()),
        width: size.0,
        height: size.1,
        visibility: shadows.report,
        ambient: AmbientReport { rays: ambient.rays, mean_occlusion },
        memory: memory::MemoryReport::now(estimate.bytes, args.resources.limit()),
        timings_ms: stages.finish(),
        warnings: warnings.clone(),
    };
    outputs.write_json(&args.output.join("report.json"), &report)?;
    outputs.commit()?;
    show_warnings(&warnings);
    say!("relume: {verdict}; mean ambient occlusion {mean_occlusion:.3} -> {}", args.output.display());
    Ok(())
}
