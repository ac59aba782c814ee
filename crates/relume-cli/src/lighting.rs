//! The irradiance every lighting command uses: the method the flags name, or `auto` for this
//! probe and these normals, with its error estimated against the reference.

use std::time::Instant;

use anyhow::{Result, bail};
use relume_prefilter::metrics::measure;
use relume_prefilter::samples::Cells;
use relume_prefilter::{
    HybridParams, Irradiance, McLookup, McParams, McSampling, Method, Remainder, Window, auto, build,
};
use relume_probe::{Direction, Probe};
use relume_raster::UvRaster;

use clap::ValueEnum;

use crate::args::{
    EstimateArg, LookupArg, MethodArg, MethodArgs, RemainderArg, SamplingArg, Setting, WindowArg,
};
use crate::report::{ErrorEstimate, Normals, Reference, Trial, params};

/// Normals taken from a mesh to validate `auto`: enough for a stable maximum.
pub const MESH_VALIDATION: usize = 1024;

/// The method the flags describe; `None` for `auto`.
pub fn method_from_args(args: &MethodArgs) -> Option<Method> {
    let window = match args.window {
        WindowArg::None => Window::None,
        WindowArg::Hann => Window::Hann,
        WindowArg::Lanczos => Window::Lanczos,
        WindowArg::Gauss => Window::Gauss,
    };
    Some(match args.method {
        MethodArg::Exact => Method::Exact { level: args.level },
        MethodArg::Sh => Method::Sh { order: args.order, window },
        MethodArg::Mc => Method::Mc(McParams {
            samples: args.samples,
            sampling: match args.sampling {
                SamplingArg::Cosine => McSampling::Cosine,
                SamplingArg::Mis => McSampling::Mis,
            },
            lookup: match args.lookup {
                LookupArg::Point => McLookup::Point,
                LookupArg::Filtered => McLookup::Filtered,
            },
            ..McParams::default()
        }),
        MethodArg::Hybrid => Method::Hybrid(HybridParams {
            remainder: match args.remainder {
                RemainderArg::Sh => Remainder::Sh(args.order),
                RemainderArg::Exact => Remainder::Exact(args.level),
            },
            max_sources: args.sources,
            threshold: args.threshold,
        }),
        MethodArg::Table => Method::Table { level: args.level, face: args.face },
        MethodArg::Auto => return None,
    })
}

/// The settings `args`'s method reads. Auto reads none: it sets its candidates' own.
fn settings_read(args: &MethodArgs) -> &'static [Setting] {
    match (args.method, args.remainder) {
        (MethodArg::Exact, _) => &[Setting::Level],
        (MethodArg::Sh, _) => &[Setting::Order, Setting::Window],
        (MethodArg::Mc, _) => &[Setting::Samples, Setting::Sampling, Setting::Lookup],
        (MethodArg::Hybrid, RemainderArg::Sh) => {
            &[Setting::Remainder, Setting::Sources, Setting::Threshold, Setting::Order]
        }
        (MethodArg::Hybrid, RemainderArg::Exact) => {
            &[Setting::Remainder, Setting::Sources, Setting::Threshold, Setting::Level]
        }
        (MethodArg::Table, _) => &[Setting::Level, Setting::Face],
        (MethodArg::Auto, _) => &[],
    }
}

/// A warning naming the method's settings that were typed but that nothing reads, beyond
/// those in `also_read` (`--order` for `--sh-json`): a typed setting is meant to change
/// something, and in silence it changed nothing.
pub fn unused_settings(args: &MethodArgs, also_read: &[Setting]) -> Option<String> {
    let read = settings_read(args);
    let unused: Vec<String> = (args.given.iter())
        .filter(|s| !read.contains(s) && !also_read.contains(s))
        .map(|s| format!("--{}", s.id()))
        .collect();
    let flags = crate::report::flags_are(&unused)?;
    let method = args.method.to_possible_value().map_or(String::new(), |v| v.get_name().to_string());
    Some(match args.method {
        MethodArg::Auto => format!(
            "{flags} not used: --method auto sets each candidate's own settings; name a --method to set them"
        ),
        _ => format!("{flags} not used by --method {method}"),
    })
}

/// An irradiance evaluator chosen from the command line, with its estimated error.
pub struct Selection {
    /// The method.
    pub method: Method,
    /// Its evaluator.
    pub irradiance: Box<dyn Irradiance>,
    /// Its error on the validation normals; `None` with `--estimate off`.
    pub error: Option<ErrorEstimate>,
    /// What the error was measured against.
    pub reference: Option<Reference>,
    /// The probe read into cells at the reference's level, where a named method's reference
    /// read them: what the ringing check takes its exact minimum from.
    pub cells: Option<Cells>,
    /// With auto: every candidate tried.
    pub tried: Option<Vec<Trial>>,
    /// Missed tolerances.
    pub warnings: Vec<String>,
}

/// Builds the method `args` name, or lets `auto` choose one for `expected_normals` normals,
/// and estimates its error on `validation` (of kind `normals`) against the reference.
pub fn select(
    probe: &Probe,
    args: &MethodArgs,
    validation: &[Direction],
    normals: Normals,
    expected_normals: usize,
) -> Result<Selection> {
    let Some(method) = method_from_args(args) else {
        if args.estimate == EstimateArg::Off {
            bail!("--estimate off leaves --method auto nothing to choose by; name a --method");
        }
        return select_auto(probe, args.tolerance, validation, normals, expected_normals);
    };
    if args.estimate == EstimateArg::Off {
        return Ok(Selection {
            irradiance: build(probe, &method)?,
            method,
            error: None,
            reference: None,
            cells: None,
            tried: None,
            warnings: vec![],
        });
    }
    // The reference first, and dropped before the method is built: the peak memory is the
    // larger of the two, not their sum (a 4k probe's exact quadrature holds 24 B per pixel).
    // The probe's cells stay: the ringing check reads its exact minimum from them.
    let t = Instant::now();
    let cells = Cells::from_probe(probe, auto::reference_level(probe))?;
    let read_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let values = auto::reference_from_cells(probe, &cells)?.eval_batch(validation);
    let reference = Reference::new(auto::reference_level(probe), t.elapsed().as_secs_f64(), read_seconds);
    let irradiance = build(probe, &method)?;
    let error = measure(irradiance.as_ref(), validation, &values);
    let mut warnings = Vec::new();
    if error.rel_max > args.tolerance {
        warnings.push(format!(
            "{} misses the tolerance {}: estimated max relative error {:.4} (rms {:.4})",
            method.label(),
            args.tolerance,
            error.rel_max,
            error.rel_rms
        ));
    }
    let error = Some(ErrorEstimate::new(&error, normals));
    Ok(Selection {
        method,
        irradiance,
        error,
        reference: Some(reference),
        cells: Some(cells),
        tried: None,
        warnings,
    })
}

/// `auto`'s choice within `tolerance`, with everything it tried.
fn select_auto(
    probe: &Probe,
    tolerance: f64,
    validation: &[Direction],
    normals: Normals,
    expected_normals: usize,
) -> Result<Selection> {
    let choice = auto::choose(probe, tolerance, validation, expected_normals)?;
    let mut warnings = Vec::new();
    if !choice.meets_tolerance {
        warnings.push(format!(
            "no method met the tolerance {tolerance}: fell back to {} (estimated max relative error {:.4})",
            choice.chosen.method.label(),
            choice.chosen.error.rel_max
        ));
    }
    let tried = choice
        .tried
        .iter()
        .map(|t| Trial {
            method: t.method.name(),
            params: params(&t.method),
            estimated_error: ErrorEstimate::new(&t.error, normals),
            build_ms: t.build_seconds * 1e3,
            eval_us_per_normal: t.eval_seconds_per_normal * 1e6,
        })
        .collect();
    Ok(Selection {
        method: choice.chosen.method.clone(),
        irradiance: choice.irradiance,
        error: Some(ErrorEstimate::new(&choice.chosen.error, normals)),
        reference: Some(Reference::new(
            choice.reference_level,
            choice.reference_seconds,
            choice.read_seconds,
        )),
        cells: None,
        tried: Some(tried),
        warnings,
    })
}

/// Up to `n` normals of covered texels, spread over the texture, and how many there are.
pub fn texel_normals(raster: &UvRaster, n: usize) -> (Vec<Direction>, usize) {
    use relume_probe::par::prelude::*;
    // Counted first and picked in a second pass, as `spread` would pick them from the whole
    // list, so that no list of every texel's normal is made; both passes run over runs of
    // texels side by side, each run starting its count where the runs before it ended.
    const RUN: usize = 1 << 16;
    let normals = |run: usize| {
        (run * RUN..((run + 1) * RUN).min(raster.texels()))
            .filter(|&i| raster.is_covered(i))
            .filter_map(|i| Direction::new(glam::Vec3::from(raster.normal[i])))
    };
    let runs = raster.texels().div_ceil(RUN);
    let counts: Vec<usize> = (0..runs).into_par_iter().map(|run| normals(run).count()).collect();
    let count = counts.iter().sum();
    let step = spread_step(count, n);
    let firsts: Vec<usize> =
        counts.iter().scan(0, |seen, c| Some(std::mem::replace(seen, *seen + c))).collect();
    let picked: Vec<Vec<Direction>> = (0..runs)
        .into_par_iter()
        .map(|run| {
            // The first of this run's normals whose place in the whole list is a multiple of step.
            let skip = (step - firsts[run] % step) % step;
            normals(run).skip(skip).step_by(step).collect()
        })
        .collect();
    (picked.concat(), count)
}

/// Up to `n` of `all`, evenly spaced.
pub fn spread(all: Vec<Direction>, n: usize) -> Vec<Direction> {
    let step = spread_step(all.len(), n);
    all.into_iter().step_by(step).collect()
}

/// The step that takes up to `n` of `len` items, evenly spaced.
fn spread_step(len: usize, n: usize) -> usize {
    len.div_ceil(n.max(1)).max(1)
}

/// The method for this probe and this mesh's texels, as `relume prefilter` chooses one.
pub fn select_for_texels(
    probe: &Probe,
    args: &MethodArgs,
    raster: &UvRaster,
    mesh: &std::path::Path,
) -> Result<Selection> {
    let (validation, count) = texel_normals(raster, MESH_VALIDATION);
    if validation.is_empty() {
        bail!("{}: no texel of the texture is covered by the mesh's UVs", mesh.display());
    }
    select(probe, args, &validation, Normals::Mesh, count)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The normals picked run by run are the ones `spread` picks from the whole list: the same
    /// texels, in the same order, whatever the number asked for.
    #[test]
    fn texel_normals_picks_what_spread_picks_from_the_whole_list() {
        let mesh = relume_raster::uv_sphere(24, 48);
        // 301 × 283 texels: two runs and a part, none a multiple of a step.
        let raster = relume_raster::rasterize(&mesh, &relume_raster::RasterOptions::new(301, 283)).unwrap();
        let all: Vec<Direction> = (0..raster.texels())
            .filter(|&i| raster.is_covered(i))
            .filter_map(|i| Direction::new(glam::Vec3::from(raster.normal[i])))
            .collect();
        assert!(all.len() > 1 << 16, "{} normals: the test needs more than one run", all.len());
        for n in [1, 7, 1024, 40_000, 1 << 20] {
            let (picked, count) = texel_normals(&raster, n);
            assert_eq!(count, all.len());
            assert_eq!(picked, spread(all.clone(), n), "n = {n}");
        }
    }
}
