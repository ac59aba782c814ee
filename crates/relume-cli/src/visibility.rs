//! Self-shadowing for `delight`, `relight` and `render`: the visibility pass under a probe, and
//! what every report says about it.

use std::path::Path;

use anyhow::Result;
use relume_prefilter::{Irradiance, Rgb};
use relume_probe::Probe;
use relume_probe::{HdrImage, luminance};
use relume_raster::{Mesh, UvRaster};
use relume_render::relight_texture;
use relume_visibility::{
    Bounced, Bounces, Correction, Lights, Mode, Occluders, Transport, Visibility, bounce, texel_visibility,
};
use serde::Serialize;

use crate::args::{MeshInput, VisibilityArg};

/// Low occluders are treated as open when they could block less than this share of the
/// method's tolerance: the rest of the budget stays with the irradiance method.
const HORIZON_SHARE_OF_TOLERANCE: f32 = 0.5;

/// A visibility pass and its report.
pub struct Shadows {
    /// The mesh's triangles, for the rays that follow.
    pub occluders: Occluders,
    /// Per texel, what the mesh blocks.
    pub visibility: Visibility,
    /// What the report says.
    pub report: VisibilityReport,
    /// The texels between the gather points of the light the mesh throws on itself: an atlas
    /// of pages spaces them as its widest page alone would.
    pub gather_stride: usize,
}

/// Texel counts of each class, and their shares of the covered texels.
#[derive(Serialize)]
pub struct Classes {
    open: usize,
    horizon: usize,
    traced: usize,
    open_share: f64,
    horizon_share: f64,
    traced_share: f64,
}

/// How much visibility changed the irradiance, E(n)/E_vis over covered texels.
#[derive(Serialize)]
pub struct CorrectionReport {
    mean: f64,
    p95: f64,
    /// `null` where some texel lost all its light.
    max: Option<f64>,
    shaded_share: f64,
    above_1_01_share: f64,
    above_1_05_share: f64,
}

/// The `visibility` part of a report.
#[derive(Serialize)]
pub struct VisibilityReport {
    mode: &'static str,
    texels: Classes,
    /// The largest share of a horizon texel's light its low occluders could block.
    horizon_bound: f32,
    rays: u64,
    rays_per_traced_texel: f64,
    rays_per_second: f64,
    triangles: usize,
    degenerate_triangles: usize,
    /// Edges used by one triangle only: holes that rays escape through.
    boundary_edges: usize,
    bvh_build_ms: f64,
    classify_ms: f64,
    trace_ms: f64,
    correction: CorrectionReport,
    /// One line: how much of the mesh shades itself, and how much that changed.
    pub verdict: String,
    /// Where a part was picked and the rest of the file could not be read to shade it, why.
    #[serde(skip)]
    rest_unread: Option<String>,
}

/// The visibility `arg` asks for, of `raster` (rasterised from `mesh`, read from `file`) under
/// `probe`; `None` for `off`.
pub fn shadows(
    arg: VisibilityArg,
    mesh: &Mesh,
    file: (&Path, &MeshInput),
    raster: &UvRaster,
    probe: &Probe,
    tolerance: f64,
) -> Result<Option<Shadows>> {
    let mode = match arg {
        VisibilityArg::Off => return Ok(None),
        VisibilityArg::On => Mode::On,
        VisibilityArg::Auto => Mode::Auto { tolerance: tolerance as f32 * HORIZON_SHARE_OF_TOLERANCE },
    };
    let lights = Lights::from_probe(probe)?;
    Ok(Some(pass(occluders(mesh, file)?, (mesh, raster), &lights, mode)))
}

/// The occluders of `mesh`, read from `path` with `input`'s flags. Where those picked a part
/// (`--object`, `--material`, `--udim`), the faces they left out are read too: they stand
/// around the part and block its light. Where the whole file cannot be read as a mesh (another
/// part has no UVs), the part is its own occluders, and the second value says why.
pub fn occluders(mesh: &Mesh, (path, input): (&Path, &MeshInput)) -> Result<(Occluders, Option<String>)> {
    if input.part_flags().is_empty() {
        return Ok((Occluders::new(mesh)?, None));
    }
    match crate::inputs::mesh(path, &input.whole()) {
        Ok(whole) => Ok((Occluders::around(mesh, &whole)?, None)),
        Err(e) => Ok((Occluders::new(mesh)?, Some(format!("{e:#}")))),
    }
}

/// The visibility of `raster` (rasterised from `mesh`) under `lights`, with its report; the
/// occluders come with why the rest of the mesh is not among them, where it is not.
pub fn pass(
    (occluders, rest_unread): (Occluders, Option<String>),
    (mesh, raster): (&Mesh, &UvRaster),
    lights: &Lights,
    mode: Mode,
) -> Shadows {
    let visibility = texel_visibility(&occluders, mesh, raster, lights, mode);
    let report = VisibilityReport { rest_unread, ..report(&visibility, &occluders, mode) };
    Shadows { occluders, visibility, report, gather_stride: relume_visibility::gather_stride(raster.width) }
}

fn report(v: &Visibility, occluders: &Occluders, mode: Mode) -> VisibilityReport {
    let s = &v.stats;
    let covered = (s.open + s.horizon + s.traced).max(1) as f64;
    let c: Correction = v.correction();
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    VisibilityReport {
        mode: match mode {
            Mode::Auto { .. } => "auto",
            Mode::On | Mode::Every => "on",
        },
        texels: Classes {
            open: s.open,
            horizon: s.horizon,
            traced: s.traced,
            open_share: s.open as f64 / covered,
            horizon_share: s.horizon as f64 / covered,
            traced_share: s.traced as f64 / covered,
        },
        horizon_bound: s.horizon_bound,
        rays: s.rays,
        rays_per_traced_texel: s.rays as f64 / s.traced.max(1) as f64,
        rays_per_second: if s.rays > 0 { s.rays as f64 / s.trace_time.as_secs_f64().max(1e-9) } else { 0.0 },
        triangles: occluders.len(),
        degenerate_triangles: occluders.degenerate,
        boundary_edges: occluders.boundary_edges,
        bvh_build_ms: ms(occluders.build_time),
        classify_ms: ms(s.classify_time),
        trace_ms: ms(s.trace_time),
        correction: CorrectionReport {
            mean: c.mean,
            p95: c.p95,
            max: c.max.is_finite().then_some(c.max),
            shaded_share: c.shaded,
            above_1_01_share: c.above_1_01,
            above_1_05_share: c.above_1_05,
        },
        verdict: verdict(&c),
        rest_unread: None,
    }
}

/// "the mesh shades 37% of its texels; visibility changed the albedo by more than 1% on 21%".
fn verdict(c: &Correction) -> String {
    if c.shaded == 0.0 {
        return "no texel is shaded: visibility not needed".into();
    }
    format!(
        "the mesh shades {:.1}% of its texels; visibility changed the albedo by more than 1% on {:.1}% and by more than 5% on {:.1}%",
        100.0 * c.shaded,
        100.0 * c.above_1_01,
        100.0 * c.above_1_05
    )
}

/// Where `--object`, `--material` or `--udim` picked a part of the mesh, the faces left out
/// block its light, but the light they throw on it is not in its texture, and counts as none;
/// or, where the rest could not be read (`rest_unread`), the part shades itself alone.
fn part_traced(mesh: &MeshInput, rest_unread: Option<&str>) -> Option<String> {
    let picked = mesh.part_flags();
    let verb = match picked.len() {
        0 => return None,
        1 => "picks",
        _ => "pick",
    };
    let picked = crate::report::and_list(&picked);
    Some(match rest_unread {
        Some(why) => format!(
            "the faces {picked} {verb} are shaded by themselves alone: the rest of the mesh could not be read to shade them ({why})"
        ),
        None => format!(
            "the faces {picked} {verb} are shaded by the whole mesh, but the light the rest throws on them is not in their texture and counts as none"
        ),
    })
}

/// A warning for a flag of the mesh's own light (`flag`, typed or not) where `--visibility off`
/// leaves it nothing: without the pass there is no light the mesh blocks or throws.
pub fn unused_without_pass(visibility: VisibilityArg, flag: Option<&str>) -> Option<String> {
    let flag = flag.filter(|_| visibility == VisibilityArg::Off)?;
    Some(format!("{flag} is not used: it needs the visibility pass, and --visibility off leaves it out"))
}

/// A warning for `--bounces` typed where `--visibility off` leaves no mesh light to bounce.
/// Bounces of 0 ask for the direct light alone, which is what no pass gives.
pub fn bounces_unused(visibility: VisibilityArg, bounces: &crate::args::BouncesOption) -> Option<String> {
    let typed = bounces.bounces.filter(|b| *b != relume_visibility::Bounces::Fixed(0));
    unused_without_pass(visibility, typed.map(|_| "--bounces"))
}

/// Warnings about the pass: holes in the mesh, and the faces `mesh`'s flags left out of it.
pub fn warnings(report: &VisibilityReport, mesh: &MeshInput) -> Vec<String> {
    let mut out: Vec<String> = part_traced(mesh, report.rest_unread.as_deref()).into_iter().collect();
    if report.boundary_edges > 0 {
        out.push(format!(
            "the mesh is not closed: {} boundary edges; rays that leave through its holes count as seeing the probe",
            report.boundary_edges
        ));
    }
    if report.degenerate_triangles > 0 {
        out.push(format!("{} degenerate triangles block no light", report.degenerate_triangles));
    }
    out
}

/// The `interreflection` part of a report: how the mesh's light on itself was gathered, what
/// share of the light it is, and for relighting, how the bounces converged.
#[derive(Serialize)]
pub struct InterreflectionReport {
    /// `captured` when delighting; `auto` or the count asked for when relighting.
    mode: String,
    /// Texels that cast their own closest-hit rays, and texels read between them.
    gather_points: usize,
    interpolated_texels: usize,
    rays: u64,
    /// Of the light's directions (cosine-weighted) that meet the mesh, the share that see the
    /// back of a face (or the surface itself, below its face plane): they bring no light.
    back_hit_share: f64,
    /// Front hits with no covered texel near: they bring no light.
    lost_hits: u64,
    /// Front hits on faces `--object` or `--material` left out: the texture does not hold the
    /// light they send, so they bring none.
    pub outside_part_hits: u64,
    gather_ms: f64,
    /// E_ind/E over covered texels, by luminance.
    indirect_share_mean: f64,
    indirect_share_p95: f64,
    /// The share of covered texels whose indirect share passes 5%.
    above_5_percent_share: f64,
    /// Relighting: the bounces taken and the last one's largest relative change.
    bounces: Option<u32>,
    residual: Option<f32>,
    /// After each bounce, its largest relative change.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    residuals: Vec<f32>,
    /// One line for the terminal.
    pub verdict: String,
}

/// The report of `transport`, with per texel the indirect light and the whole light (E/π).
fn interreflection_report(
    mode: String,
    transport: &Transport,
    (indirect, total): (&[Rgb<f32>], &[Rgb<f32>]),
    bounced: Option<&Bounced>,
) -> InterreflectionReport {
    let s = &transport.stats;
    let mut shares: Vec<f64> = (0..total.len())
        .filter(|&i| luminance(total[i]) > 0.0)
        .map(|i| (luminance(indirect[i]) / luminance(total[i])).clamp(0.0, 1.0) as f64)
        .collect();
    shares.sort_by(f64::total_cmp);
    let n = shares.len().max(1) as f64;
    let mean = shares.iter().sum::<f64>() / n;
    let p95 =
        shares.get((shares.len() * 95 / 100).min(shares.len().saturating_sub(1))).copied().unwrap_or(0.0);
    let above = shares.iter().filter(|v| **v > 0.05).count() as f64 / n;
    let (bounces, residual) = (bounced.map(|b| b.bounces), bounced.and_then(|b| b.residuals.last().copied()));
    let mut verdict = format!(
        "the mesh's own light is {:.1}% of the light on average, {:.1}% at the 95th percentile, above 5% on {:.1}% of texels",
        100.0 * mean,
        100.0 * p95,
        100.0 * above
    );
    if let Some(b) = bounced {
        let bounces = crate::report::counted(b.bounces as usize, "bounce");
        verdict += &format!("; {bounces}, last change {:.3}%", 100.0 * residual.unwrap_or(0.0));
    }
    InterreflectionReport {
        mode,
        gather_points: s.points,
        interpolated_texels: s.interpolated,
        rays: s.rays,
        back_hit_share: s.back_weight / (s.back_weight + s.front_weight).max(f64::MIN_POSITIVE),
        lost_hits: s.lost_hits,
        outside_part_hits: s.outside_part_hits,
        gather_ms: s.time.as_secs_f64() * 1e3,
        indirect_share_mean: mean,
        indirect_share_p95: p95,
        above_5_percent_share: above,
        bounces,
        residual,
        residuals: bounced.map(|b| b.residuals.clone()).unwrap_or_default(),
        verdict,
    }
}

/// The light the mesh throws on itself from its captured radiance, per texel E_ind/π and the
/// share of it read from texels that cannot be trusted (clipped or uncovered).
pub struct CapturedLight {
    pub light: Vec<Rgb<f32>>,
    pub untrusted: Vec<f32>,
    pub transport: Transport,
}

/// Gathers `radiance` (the captured texture, per texel) over the mesh, `clipped` marking
/// texels whose capture clipped.
pub fn captured_light(
    shadows: &Shadows,
    (mesh, raster): (&Mesh, &UvRaster),
    radiance: &[Rgb<f32>],
    clipped: Option<&[bool]>,
) -> CapturedLight {
    let transport =
        Transport::with_stride(&shadows.occluders, mesh, raster, &shadows.visibility, shadows.gather_stride);
    let light = transport.gather(radiance);
    let clipped_light = clipped.map(|c| {
        let masked: Vec<Rgb<f32>> =
            radiance.iter().zip(c).map(|(l, clip)| if *clip { *l } else { [0.0; 3] }).collect();
        transport.gather(&masked)
    });
    let filled = transport.filled_share();
    let untrusted = (0..light.len())
        .map(|i| {
            let all = luminance(light[i]);
            let clipped = clipped_light.as_ref().map_or(0.0, |c| luminance(c[i]));
            if all > 0.0 { (clipped / all + filled[i]).min(1.0) } else { 0.0 }
        })
        .collect();
    CapturedLight { light, untrusted, transport }
}

/// The report of a delight's captured interreflection, `total` being the solve's E/π and
/// `scale` its calibration, which brought the captured light into the probe's units.
pub fn captured_report(
    captured: &CapturedLight,
    (total, scale): (&[Rgb<f32>], f32),
) -> InterreflectionReport {
    let light: Vec<Rgb<f32>> = captured.light.iter().map(|v| v.map(|x| x * scale)).collect();
    interreflection_report("captured".into(), &captured.transport, (&light, total), None)
}

/// Relit radiance `direct` (ρ·E_vis/π + Le per texel) with the bounces of the mesh's own light,
/// and the report; `indirect` of the result is what to add to E_vis/π.
pub fn bounced(
    shadows: &Shadows,
    (mesh, raster): (&Mesh, &UvRaster),
    (albedo, direct): (&[Rgb<f32>], &[Rgb<f32>]),
    bounces: Bounces,
) -> (Bounced, InterreflectionReport) {
    let transport =
        Transport::with_stride(&shadows.occluders, mesh, raster, &shadows.visibility, shadows.gather_stride);
    let lit = bounce(&transport, albedo, direct, bounces);
    // The share of each texel's radiance that came back from the mesh: ρ·E_ind/π over L.
    let ind: Vec<Rgb<f32>> =
        (0..direct.len()).map(|i| [0, 1, 2].map(|c| albedo[i][c] * lit.indirect[i][c])).collect();
    let mode = match bounces {
        Bounces::Auto => "auto".to_string(),
        Bounces::Fixed(n) => n.to_string(),
    };
    let report = interreflection_report(mode, &transport, (&ind, &lit.radiance), Some(&lit));
    (lit, report)
}

/// The texture `albedo` relit under `irradiance` with the mesh's shadows, when given, and,
/// unless `bounces` is 0, the light it throws on itself (with its report); plus the optional
/// emission, grown `gutter` texels.
pub fn relit(
    (mesh, raster): (&Mesh, &UvRaster),
    (albedo, emission): (&HdrImage, Option<&HdrImage>),
    (irradiance, shadows): (&dyn Irradiance, Option<&Shadows>),
    (bounces, gutter): (Bounces, usize),
) -> Result<(HdrImage, Option<InterreflectionReport>)> {
    let Some(shadows) = shadows else {
        return Ok((relight_texture(raster, albedo, emission, (irradiance, None, None), gutter)?, None));
    };
    let blocked = Some(shadows.visibility.blocked.as_slice());
    if bounces == Bounces::Fixed(0) {
        return Ok((relight_texture(raster, albedo, emission, (irradiance, blocked, None), gutter)?, None));
    }
    let direct = relight_texture(raster, albedo, emission, (irradiance, blocked, None), 0)?;
    let (lit, report) = bounced(shadows, (mesh, raster), (albedo.pixels(), direct.pixels()), bounces);
    let lighting = (irradiance, blocked, Some(lit.indirect.as_slice()));
    Ok((relight_texture(raster, albedo, emission, lighting, gutter)?, Some(report)))
}
