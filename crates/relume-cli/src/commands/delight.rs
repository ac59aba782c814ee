//! `relume delight`: the diffuse map from a mesh, its captured radiance texture and a probe.

use anyhow::{Result, bail};
use relume_albedo::{
    AboveOne, Calibration, Captured, Counts, Fill, Indirect, KeepIrradiance, Solution, SolveOptions,
    TexelStatus,
};
use relume_probe::io::WriteOptions;
use relume_probe::{HdrImage, color::Tonemap};
use relume_raster::{Atlas, Mesh, Positions};
use serde::Serialize;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

use crate::args::{DelightArgs, InterreflectionArg, MeshInput, VisibilityArg};
use crate::inputs::{self, BadPixelPolicy, LoadedProbe, PageInput, ProbePixels, Texture};
use crate::lighting::{self, Selection};
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::report::{MethodReport, show_warnings};
use crate::stages::{Stages, Timings};
use crate::visibility::{self, CapturedLight, InterreflectionReport, Shadows, VisibilityReport};

/// Everything `delight` reads.
struct Inputs {
    /// The faces solved: the mesh's, or every page's in the atlas.
    mesh: Mesh,
    /// The flags that read them, without any that pick a page where there are several.
    input: MeshInput,
    /// Their capture: the texture, or every page's in the atlas.
    texture: Texture,
    /// Where there are several pages, their atlas.
    paged: Option<Paged>,
    emission: Option<HdrImage>,
    mask: Option<Vec<bool>>,
    probe: LoadedProbe,
}

/// A scoped thread's result; a panic in it goes on in the caller.
fn joined<T>(handle: std::thread::ScopedJoinHandle<'_, T>) -> T {
    handle.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

/// One page's faces and capture, read with its flags side by side.
fn read_page(args: &DelightArgs, page: &PageInput) -> Result<(Mesh, Texture)> {
    let (mesh, texture) = std::thread::scope(|scope| {
        let mesh = scope.spawn(|| inputs::mesh(&args.mesh, &page.input));
        let picked = inputs::load_options(&page.input);
        let (gain, clip) = (args.units.gain(), args.units.clip_level());
        let texture = inputs::texture(&page.path, (&args.images, &picked), gain, clip);
        (joined(mesh), texture)
    });
    let (mesh, texture) = (mesh?, texture?);
    let size = (texture.image.width(), texture.image.height());
    if size.0 < 2 || size.1 < 2 {
        bail!("{}: a {}x{} texture is too small to solve", page.path.display(), size.0, size.1);
    }
    Ok((mesh, texture))
}

/// Several pages as one mesh and one capture, laid out in an atlas whose gaps keep each
/// page's gutter off the others.
fn atlas_of(args: &DelightArgs, pages: &[PageInput], read: Vec<(Mesh, Texture)>) -> Result<Solved> {
    let sized: Vec<inputs::AtlasPage> = pages
        .iter()
        .zip(&read)
        .map(|(page, (mesh, t))| (&page.input, mesh, (t.image.width(), t.image.height())))
        .collect();
    let gap = 2 * args.gutter.gutter.max(1);
    let mut atlas = inputs::atlas(&args.mesh, &args.mesh_input, &sized, gap)?.map_err(|why| {
        anyhow::anyhow!(
            "{}: its pages are solved at once in one texture, and {why}; solve a page at a time with --material or --udim",
            args.mesh.display()
        )
    })?;
    let images: Vec<&HdrImage> = read.iter().map(|(_, t)| &t.image).collect();
    let clipped = read.iter().any(|(_, t)| t.clipped.is_some()).then(|| {
        let masks: Vec<Vec<bool>> = read
            .iter()
            .map(|(_, t)| t.clipped.clone().unwrap_or_else(|| vec![false; t.image.pixels().len()]))
            .collect();
        atlas.assemble_values(&masks.iter().map(Vec::as_slice).collect::<Vec<_>>(), false)
    });
    let texture = Texture { image: atlas.assemble(&images)?, clipped, hdr: read.iter().all(|(_, t)| t.hdr) };
    let named = pages.iter().zip(read).map(|(page, (mesh, _))| (page.input.page_name(), mesh)).collect();
    // The atlas's faces are the ones solved; it keeps the pages' places.
    let mesh = std::mem::take(&mut atlas.mesh);
    Ok((mesh, texture, Some((atlas, named))))
}

/// The faces solved, their capture, and where there are several pages, their atlas.
type Solved = (Mesh, Texture, Option<Paged>);

/// The atlas several pages are solved in, and each page's name and faces, as read.
type Paged = (Atlas, Vec<(String, Mesh)>);

/// Reads the pages and probe side by side, then the emission and mask. Errors are reported in
/// the order the reads would have run one after another, so that a message does not depend
/// on timing.
fn read_inputs(args: &DelightArgs, pages: &[PageInput]) -> Result<Inputs> {
    let gain = args.units.gain();
    let (read, probe) = std::thread::scope(|scope| {
        let probe = scope
            .spawn(|| inputs::probe(&args.probe, &args.probe_input, &args.images, BadPixelPolicy::Refuse));
        let read: Result<Vec<(Mesh, Texture)>> = pages.iter().map(|page| read_page(args, page)).collect();
        (read, joined(probe))
    });
    let mut read = read?;
    let (mesh, texture, paged) = if read.len() == 1 {
        let (mesh, texture) = read.remove(0);
        (mesh, texture, None)
    } else {
        atlas_of(args, pages, read)?
    };
    let input = match pages {
        [one] => one.input.clone(),
        _ => args.mesh_input.clone(),
    };
    let size = (texture.image.width(), texture.image.height());
    let emission = args
        .emission
        .as_ref()
        .map(|p| inputs::texture_of_size(p, &args.images, gain, size, "emission").map(|t| t.image))
        .transpose()?;
    let mask = args.reference_mask.as_ref().map(|p| inputs::mask(p, &args.images, size)).transpose()?;
    Ok(Inputs { mesh, input, texture, paged, emission, mask, probe: probe? })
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

/// The images `delight` writes, each once per page where there are several: the albedo, its
/// PNG and the confidence map.
fn image_outputs(args: &DelightArgs, pages: &[PageInput]) -> Vec<PathBuf> {
    let named = [Some(&args.output), args.png.as_ref(), args.confidence.as_ref()];
    let per_page = |path: &PathBuf| -> Vec<PathBuf> {
        match pages {
            [_] => vec![path.clone()],
            _ => pages.iter().map(|p| crate::outputs::page_path(path, &p.input.page_name())).collect(),
        }
    };
    named.into_iter().flatten().flat_map(per_page).collect()
}

/// Plans the albedo, its PNG, the confidence map (each per page), the asset and the report.
fn plan(args: &DelightArgs, pages: &[PageInput]) -> Result<Outputs> {
    if let Some(path) = args.glb.as_deref().filter(|p| !crate::outputs::is_glb(p)) {
        bail!("{}: --glb writes binary glTF; name a .glb file", path.display());
    }
    let images = image_outputs(args, pages);
    let mut planned: Vec<(&Path, Kind)> = images.iter().map(|p| (p.as_path(), Kind::Image)).collect();
    planned.extend(args.glb.as_deref().map(|p| (p, Kind::Other)));
    planned.extend(args.report.report.as_deref().map(|p| (p, Kind::Other)));
    let mut inputs = vec![args.mesh.clone()];
    inputs.extend(pages.iter().map(|p| p.path.clone()));
    inputs.extend(args.emission.iter().chain(&args.reference_mask).cloned());
    inputs.extend(crate::inputs::probe_files(&args.probe, &args.probe_input)?);
    Outputs::plan(&planned, &inputs)
}

/// What delighting needs at its peak, from the headers of its inputs: the mesh, the decoded
/// images and probe, the probe's sources, and per texel the raster and the solve.
fn memory_estimate(args: &DelightArgs, pages: &[PageInput]) -> Result<memory::Estimate> {
    let probe_files = crate::inputs::probe_files(&args.probe, &args.probe_input)?;
    let others = [args.emission.as_ref(), args.reference_mask.as_ref()];
    let image_files = pages.iter().map(|p| &p.path).chain(others.into_iter().flatten());
    memory::refuse_oversized(image_files.chain(&probe_files), args.images.max_pixels)?;
    let probe = memory::probe(&probe_files);
    let radiances: Vec<memory::TextureSize> = pages
        .iter()
        .map(|p| memory::TextureSize::of(&p.path, &crate::inputs::load_options(&p.input)))
        .collect();
    for radiance in &radiances {
        radiance.refuse_oversized(args.images.max_pixels)?;
    }
    let mut captures: memory::Cost = radiances.iter().map(memory::TextureSize::cost).sum();
    // Several pages are solved in an atlas, every texel of which the fill fills.
    let texels = memory::atlas_texels(&radiances, 2 * args.gutter.gutter.max(1) as u64);
    let mesh = memory::MeshSize::of(&args.mesh);
    let mut meshes = mesh.cost();
    // Several pages are read, then assembled into the atlas, which is all the solve holds of
    // them; each page's faces stay beside the atlas's.
    if pages.len() > 1 {
        let atlas = memory::IMAGE_PER_PIXEL * texels;
        // Pages are read one after another, each beside those read before it.
        let (mut before, mut reading) = (0u64, 0u64);
        for cost in radiances.iter().map(memory::TextureSize::cost) {
            reading = reading.max(before.saturating_add(cost.reading));
            before = before.saturating_add(cost.held);
        }
        captures = memory::Cost { reading: reading.max(before.saturating_add(atlas)), held: atlas };
        meshes = meshes + mesh.cost();
    }
    meshes = meshes
        + match args.visibility.visibility {
            VisibilityArg::Off => mesh.rasterising(),
            VisibilityArg::On | VisibilityArg::Auto => memory::traced_against(&mesh, pages),
        };
    let images = captures + others.into_iter().flatten().map(|p| memory::image(p)).sum();
    // The mesh, texture and probe are read side by side.
    let inputs = meshes + probe + images;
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
    let named = match radiances.as_slice() {
        [one] => one.named(),
        _ => format!("{} pages of {}", radiances.len(), args.mesh.display()),
    };
    Ok(memory::Estimate::new(inputs, per_texel * texels, format!("delighting {named}"), advice))
}

/// One page's outputs: its name (`None` for the one page of a run), faces, albedo and confidence.
type PageOut<'a> = (Option<&'a str>, &'a Mesh, Cow<'a, HdrImage>, Cow<'a, [f32]>);

/// Each page's name, faces, albedo and confidence, and where there are several, summary: the
/// solution's own for one page, cut out of the atlas for several. A texel of a page is the one
/// its faces cover, in the page or in the margin it repeats in.
fn page_outputs<'a>(
    (mesh, paged): Faces<'a>,
    solution: &'a Solution,
) -> Result<(Vec<PageOut<'a>>, Vec<PageSummary>)> {
    let Some((atlas, pages)) = paged else {
        let one: PageOut = (None, mesh, Cow::Borrowed(&solution.albedo), Cow::Borrowed(&solution.confidence));
        return Ok((vec![one], Vec::new()));
    };
    let covered: Vec<bool> = solution.status.iter().map(|s| *s != TexelStatus::Empty).collect();
    let cut = |(k, (name, mesh)): (usize, &'a (String, Mesh))| -> Result<(PageOut<'a>, PageSummary)> {
        let albedo = atlas.cut(&solution.albedo, &covered, k)?;
        let confidence = atlas.cut_values(&solution.confidence, &covered, k);
        let summary = page_summary(&atlas.cut_values(&solution.status, &covered, k), &albedo);
        Ok(((Some(name.as_str()), mesh, Cow::Owned(albedo), Cow::Owned(confidence)), summary))
    };
    pages.iter().enumerate().map(cut).collect::<Result<Vec<_>>>().map(|cut| cut.into_iter().unzip())
}

/// The faces solved, and where there are several pages, their atlas.
type Faces<'a> = (&'a Mesh, Option<&'a Paged>);

/// What one page of several holds: its texels' counts and its valid albedo's statistics.
struct PageSummary {
    texels: PageCounts,
    albedo: relume_albedo::AlbedoStats,
}

/// One page's texels: those its faces cover, and why those not solved were not.
#[derive(Clone, Copy, Default, Serialize)]
struct PageCounts {
    covered: usize,
    valid: usize,
    below_floor: usize,
    clipped: usize,
    no_normal: usize,
}

/// A page's summary from its texels' `status` and its `albedo`, cut out of the atlas, whose
/// valid texels the fill left as the solve made them.
fn page_summary(status: &[TexelStatus], albedo: &HdrImage) -> PageSummary {
    let mut texels = PageCounts::default();
    for s in status {
        let count = match s {
            TexelStatus::Empty => continue,
            TexelStatus::Valid => &mut texels.valid,
            TexelStatus::BelowFloor => &mut texels.below_floor,
            TexelStatus::Clipped => &mut texels.clipped,
            TexelStatus::NoNormal => &mut texels.no_normal,
        };
        *count += 1;
        texels.covered += 1;
    }
    PageSummary { texels, albedo: relume_albedo::statistics(albedo.pixels(), status) }
}

/// The albedo, its PNG and the confidence map of each page, and the asset of them all, whose
/// one page without a name of its own is named as `input` picks it.
fn write(
    args: &DelightArgs,
    (faces, input): (Faces, &MeshInput),
    solution: &Solution,
    outputs: &Outputs,
) -> Result<Vec<PageSummary>> {
    let options = WriteOptions {
        tonemap: Tonemap::Clamp,
        pixel_type: args.pixel_type.unwrap_or(crate::args::PixelTypeArg::Half).into(),
        ..Default::default()
    };
    let (pages, summaries) = page_outputs(faces, solution)?;
    for (name, _, albedo, confidence) in &pages {
        let named = |path: &PathBuf| name.map_or(path.clone(), |n| crate::outputs::page_path(path, n));
        outputs.write_image(&named(&args.output), albedo, &options)?;
        if let Some(path) = &args.png {
            outputs.write_image(&named(path), albedo, &options)?;
        }
        if let Some(path) = &args.confidence {
            let (w, h) = (albedo.width(), albedo.height());
            let image = HdrImage::new(w, h, confidence.iter().map(|c| [*c; 3]).collect())?;
            outputs.write_image(&named(path), &image, &options)?;
        }
    }
    if let Some(path) = &args.glb {
        let own = input.page_name();
        let parts: Vec<(&str, &Mesh, &HdrImage)> = pages
            .iter()
            .map(|(name, mesh, albedo, _)| (name.unwrap_or(&own), *mesh, albedo.as_ref()))
            .collect();
        outputs.write_asset(path, &parts)?;
    }
    Ok(summaries)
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
    /// Each texture page, where there are several: solved at once in one atlas of `width` by
    /// `height` texels.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pages: Vec<PageReport>,
    memory: memory::MemoryReport,
    timings_ms: Timings,
    warnings: Vec<String>,
}

/// One texture page of the `--report` of `relume delight`.
#[derive(Serialize)]
struct PageReport {
    page: String,
    radiance: String,
    output: String,
    width: usize,
    height: usize,
    texels: PageCounts,
    albedo: AlbedoStats,
}

/// The pages' reports, where there are several.
fn page_reports(
    args: &DelightArgs,
    (pages, paged): (&[PageInput], Option<&Paged>),
    summaries: &[PageSummary],
) -> Vec<PageReport> {
    let Some((atlas, _)) = paged else { return Vec::new() };
    let report = |((page, place), summary): ((&PageInput, &relume_raster::Place), &PageSummary)| {
        let s = &summary.albedo;
        PageReport {
            page: page.input.page_name(),
            radiance: page.path.display().to_string(),
            output: crate::outputs::page_path(&args.output, &page.input.page_name()).display().to_string(),
            width: place.width,
            height: place.height,
            texels: summary.texels,
            albedo: AlbedoStats { mean: s.mean, p01: s.p01, p99: s.p99 },
        }
    };
    pages.iter().zip(&atlas.places).zip(summaries).map(report).collect()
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
    (args, pages, paged): (&DelightArgs, &[PageInput], Option<&Paged>),
    summaries: &[PageSummary],
    (pixels, selection): (&ProbePixels, &Selection),
    (visibility, interreflection): (Option<VisibilityReport>, Option<InterreflectionReport>),
    solution: &Solution,
    (timings, memory): (Timings, memory::MemoryReport),
    warnings: Vec<String>,
) -> DelightReport {
    let s = &solution.stats;
    DelightReport {
        mesh: args.mesh.display().to_string(),
        radiance: pages.iter().map(|p| p.path.display().to_string()).collect::<Vec<_>>().join(", "),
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
        pages: page_reports(args, (pages, paged), summaries),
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
    let file = (args.mesh.as_path(), &inputs.input);
    let (pass, tolerance) = (args.visibility.visibility, args.method.tolerance);
    let mut shadows = visibility::shadows(pass, &inputs.mesh, file, raster, &inputs.probe.probe, tolerance)?;
    // An atlas of pages gathers as densely as its widest page alone would.
    if let (Some(s), Some((atlas, _))) = (&mut shadows, &inputs.paged) {
        let widest = atlas.places.iter().map(|p| p.width).max().unwrap_or(atlas.width);
        s.gather_stride = relume_visibility::gather_stride(widest);
    }
    Ok(shadows)
}

/// The pages to solve: one per `--page`, or those of `--radiance`. Several are refused with
/// the flags that hold one texture's data.
fn pages(args: &DelightArgs) -> Result<Vec<PageInput>> {
    let pages = inputs::pages(&args.mesh, &args.mesh_input, &args.page, args.radiance.as_deref())?;
    if pages.len() > 1 && (args.emission.is_some() || args.reference_mask.is_some()) {
        bail!(
            "{}: its {} pages are solved at once, and --emission and --reference-mask are one texture's; solve a page at a time with --material",
            args.mesh.display(),
            pages.len()
        );
    }
    Ok(pages)
}

/// The faces whose loader's warnings are shown: a page's where there are several, since they
/// say what the file says, less the advice to pick one page.
fn warned_faces<'a>(mesh: &'a Mesh, paged: Option<&'a Paged>) -> &'a Mesh {
    paged.and_then(|(_, pages)| pages.first()).map_or(mesh, |(_, page)| page)
}

/// `relume delight`
pub fn run(args: &DelightArgs) -> Result<()> {
    let pages = pages(args)?;
    let outputs = plan(args, &pages)?;
    let estimate = memory_estimate(args, &pages)?;
    estimate.check(args.resources.limit())?;
    let stages = Stages::new(8);
    let inputs = stages.run("load", "loading", || read_inputs(args, &pages))?;
    let texture_hdr = inputs.texture.hdr;
    let size = (inputs.texture.image.width(), inputs.texture.image.height());
    // Only the mesh's own shadows and light need the texels' positions.
    let positions = match args.visibility.visibility {
        VisibilityArg::Off => Positions::Skip,
        VisibilityArg::On | VisibilityArg::Auto => Positions::Keep,
    };
    let mut raster = stages.run("raster", "rasterising", || {
        inputs::raster(&inputs.mesh, &args.mesh, &inputs.input, size, (0, positions))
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
    let raster_warnings = inputs::raster_warnings(&raster, &inputs.input);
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
    let faces = (&inputs.mesh, inputs.paged.as_ref());
    let summaries =
        stages.run("write", "writing", || write(args, (faces, &inputs.input), &solution, &outputs))?;
    let timings = stages.finish();
    let mut warnings = inputs::probe_warnings(&inputs.probe);
    warnings.extend(unused_flags(args, &pages, texture_hdr));
    warnings.extend(selection.warnings.iter().cloned());
    warnings.extend(raster_warnings);
    warnings.extend(count_warnings(&solution, args.clamp, args.no_fill));
    warnings.extend(page_warnings(&pages, &summaries, args.no_fill));
    warnings.extend(inputs::mesh_warnings(warned_faces(&inputs.mesh, inputs.paged.as_ref()), &args.mesh));
    warnings.extend(shadows.iter().flat_map(|s| visibility::warnings(&s.report, &inputs.input)));
    show_warnings(&warnings);
    if let Some(s) = &shadows {
        say!("relume: visibility: {}", s.report.verdict);
    }
    if let Some(r) = &interreflection {
        say!("relume: interreflection: {}", r.verdict);
    }
    print_summary(args, (&pages, &summaries), &selection, &solution);
    if let Some(path) = &args.report.report {
        let memory = memory::MemoryReport::now(estimate.bytes, args.resources.limit());
        let visibility = shadows.map(|s| s.report);
        let report = report(
            (args, &pages, inputs.paged.as_ref()),
            &summaries,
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

/// A page that the totals hide: most of its texels, or all, not solved.
fn page_warnings(pages: &[PageInput], summaries: &[PageSummary], no_fill: bool) -> Vec<String> {
    let rest = if no_fill { "black" } else { "filled from their neighbours" };
    let warning = |(page, summary): (&PageInput, &PageSummary)| {
        let c = summary.texels;
        let name = page.input.page_name();
        if c.valid == 0 {
            Some(format!(
                "page {name}: no covered texel could be solved ({} under the irradiance floor, {} clipped, {} without a normal), so its albedo is {}",
                c.below_floor,
                c.clipped,
                c.no_normal,
                if no_fill { "black" } else { "filled from the other pages'" }
            ))
        } else if c.valid * 2 < c.covered {
            let percent = 100.0 * c.valid as f64 / c.covered as f64;
            Some(format!(
                "page {name}: only {percent:.1}% of its covered texels could be solved; the rest are {rest}"
            ))
        } else {
            None
        }
    };
    pages.iter().zip(summaries).filter_map(warning).collect()
}

/// A line per page, where there are several, under the run's.
fn print_pages(pages: &[PageInput], summaries: &[PageSummary]) {
    for (page, summary) in pages.iter().zip(summaries) {
        let (c, m) = (summary.texels, summary.albedo.mean);
        say!(
            "relume:   page {}: {} of {} texels valid; albedo mean {:.3} {:.3} {:.3}",
            page.input.page_name(),
            c.valid,
            c.covered,
            m[0],
            m[1],
            m[2]
        );
    }
}

/// The typed flags that changed nothing: a method's settings it does not read, a clip level
/// for an HDR capture (`texture_hdr`), which has no codes, and the output flags no output takes.
fn unused_flags(args: &DelightArgs, pages: &[PageInput], texture_hdr: bool) -> Vec<String> {
    let mut warnings: Vec<String> = lighting::unused_settings(&args.method, &[]).into_iter().collect();
    let captured = args.interreflection.interreflection == Some(InterreflectionArg::Captured);
    let interreflection = captured.then_some("--interreflection captured");
    warnings.extend(visibility::unused_without_pass(args.visibility.visibility, interreflection));
    if args.units.clip_level.is_some() && texture_hdr {
        let files: Vec<String> = pages.iter().map(|p| p.path.display().to_string()).collect();
        let is = if files.len() == 1 { "is" } else { "are" };
        warnings.push(format!(
            "--clip-level is not used: {} {is} HDR, whose texels have no 8-bit code to clip at",
            crate::report::and_list(&files)
        ));
    }
    let images = image_outputs(args, pages);
    let images: Vec<&Path> = images.iter().map(PathBuf::as_path).collect();
    warnings.extend(crate::outputs::unused_output_flags(&images, None, args.pixel_type));
    warnings
}

/// The one line that says what the run did, and where there are several pages, a line each.
fn print_summary(
    args: &DelightArgs,
    (pages, summaries): (&[PageInput], &[PageSummary]),
    selection: &Selection,
    solution: &Solution,
) {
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
        match pages {
            [_] => args.output.display().to_string(),
            _ => crate::report::and_list(
                &pages
                    .iter()
                    .map(|p| crate::outputs::page_path(&args.output, &p.input.page_name())
                        .display()
                        .to_string())
                    .collect::<Vec<_>>(),
            ),
        }
    );
    print_pages(pages, summaries);
}
