//! Self-shadowing for `delight`, `relight` and `render`: the visibility pass under a probe, and
//! what every report says about it.

use anyhow::Result;
use relume_probe::Probe;
use relume_raster::{Mesh, UvRaster};
use relume_visibility::{Correction, Lights, Mode, Occluders, Visibility, texel_visibility};
use serde::Serialize;

use crate::args::VisibilityArg;

/// Low occluders are treated as open when they could block less than this share of the
/// method's tolerance: the rest of the budget stays with the irradiance method.
const HORIZON_SHARE_OF_TOLERANCE: f32 = 0.5;

/// A visibility pass and its report.
pub struct Shadows {
    /// Per texel, what the mesh blocks.
    pub visibility: Visibility,
    /// What the report says.
    pub report: VisibilityReport,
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
}

/// The visibility `arg` asks for, of `raster` (rasterised from `mesh`) under `probe`; `None`
/// for `off`.
pub fn shadows(
    arg: VisibilityArg,
    mesh: &Mesh,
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
    Ok(Some(pass(&Occluders::new(mesh)?, (mesh, raster), &lights, mode)))
}

/// The visibility of `raster` (rasterised from `mesh`) under `lights`, with its report.
pub fn pass(
    occluders: &Occluders,
    (mesh, raster): (&Mesh, &UvRaster),
    lights: &Lights,
    mode: Mode,
) -> Shadows {
    let visibility = texel_visibility(occluders, mesh, raster, lights, mode);
    let report = report(&visibility, occluders, mesh, mode);
    Shadows { visibility, report }
}

fn report(v: &Visibility, occluders: &Occluders, mesh: &Mesh, mode: Mode) -> VisibilityReport {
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
        boundary_edges: relume_visibility::boundary_edges(mesh),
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

/// Warnings about the pass: holes in the mesh.
pub fn warnings(report: &VisibilityReport) -> Vec<String> {
    let mut out = Vec::new();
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
