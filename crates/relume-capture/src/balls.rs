//! Two photos of one mirror ball, taken from directions apart, merged into one lat-long
//! probe (Debevec's method). Each view sees its own blind spot behind the ball and its own
//! camera (and photographer) at its centre; the other view sees both well. Each output
//! direction blends the views by their reliability there, with no weight for a view inside
//! the cone around its own camera.

use glam::Vec3;
use relume_probe::par::prelude::*;
use relume_probe::{Direction, Error, HdrImage, Mapping, Probe, Result, Rotation, luminance};

/// How to merge two views.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallsOptions {
    /// The lat-long output's width (its height is half).
    pub width: usize,
    /// Half-angle in degrees of the cone about each view's camera that the view does not
    /// contribute to: the camera, tripod and photographer stand there.
    pub camera_cone: f32,
    /// Search this many degrees either side of the given angle for the one where the views
    /// agree best; 0 keeps the angle.
    pub refine: f64,
}

impl Default for BallsOptions {
    fn default() -> Self {
        BallsOptions { width: 512, camera_cone: 20.0, refine: 0.0 }
    }
}

/// Two views merged.
#[derive(Clone, Debug)]
pub struct MergedBalls {
    /// The probe, in view A's frame: A's camera is on +Z.
    pub probe: Probe,
    /// The angle used between the views, in degrees (refined if asked).
    pub angle: f64,
    /// Whether the refined angle lies within half a degree of the searched range's end, or of
    /// the closest the camera cones allow: the views' best agreement may lie beyond it.
    pub at_search_edge: bool,
    /// Each view's share of the total blending weight over the sphere.
    pub shares: [f64; 2],
    /// Where the views disagree.
    pub disagreement: Disagreement,
}

/// Where both views see a direction well and still show different light: a person, a moved
/// object, or a wrong angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disagreement {
    /// The relative difference past which two views disagree: three times their median
    /// difference (their noise), at least 5%.
    pub threshold: f64,
    /// The share of the sphere where they disagree.
    pub share: f64,
    /// The mean direction of that region, when there is one.
    pub toward: Option<[f32; 3]>,
    /// The median relative difference where both see.
    pub median: f64,
}

/// Merges ball photos `a` and `b` (each cropped to the ball's square). View B's camera is
/// view A's turned by `angle` degrees about +Y (right-hand rule: at 90°, B's camera stands
/// where A's +X points).
pub fn merge_balls(a: &HdrImage, b: &HdrImage, angle: f64, options: &BallsOptions) -> Result<MergedBalls> {
    if !(options.width >= 8 && options.width.is_multiple_of(2)) {
        return Err(Error::parameter(
            "width",
            format!("{}: the output's width must be even and at least 8", options.width),
        ));
    }
    if !angle.is_finite() || !far_enough(angle, options) {
        return Err(Error::parameter(
            "angle",
            format!(
                "{angle}°: the views must stand twice the camera cone ({}°) apart or more, and they are {:.1}° apart",
                2.0 * options.camera_cone,
                separation(angle)
            ),
        ));
    }
    let view_a = Probe::new(a.clone(), Mapping::MirrorBall, Rotation::IDENTITY)?;
    let (angle, at_search_edge) =
        if options.refine > 0.0 { refine_angle(&view_a, b, angle, options)? } else { (angle, false) };
    let view_b = Probe::new(b.clone(), Mapping::MirrorBall, Rotation::yaw_degrees(angle as f32))?;
    let views = Views { a: &view_a, b: &view_b, angle, cone: options.camera_cone };
    let (w, h) = (options.width, options.width / 2);
    let grid = Probe::new(HdrImage::filled(w, h, [0.0; 3]), Mapping::LatLong, Rotation::IDENTITY)?;
    let blended: Vec<Blend> =
        (0..w * h).into_par_iter().map(|i| views.blend(grid.pixel_direction(i % w, i / w))).collect();
    let solid = grid.geometry().solid_angles();
    let shares = weight_shares(&blended, &solid);
    let disagreement = disagreement(&blended, &solid);
    let image = HdrImage::new(w, h, blended.iter().map(|b| b.value).collect())?;
    Ok(MergedBalls {
        probe: Probe::new(image, Mapping::LatLong, Rotation::IDENTITY)?,
        angle,
        at_search_edge,
        shares,
        disagreement,
    })
}

/// The angle between the two cameras, in [0°, 180°], whatever turn `angle` names.
fn separation(angle: f64) -> f64 {
    let turn = angle.rem_euclid(360.0);
    turn.min(360.0 - turn)
}

/// Whether views `angle` apart leave each one's camera cone to the other.
fn far_enough(angle: f64, options: &BallsOptions) -> bool {
    separation(angle) >= 2.0 * f64::from(options.camera_cone)
}

/// The two views in the world.
struct Views<'a> {
    a: &'a Probe,
    b: &'a Probe,
    angle: f64,
    cone: f32,
}

/// One direction's blend.
#[derive(Clone, Copy, Debug)]
struct Blend {
    value: [f32; 3],
    weights: [f32; 2],
    /// |L_a − L_b| / (L_a + L_b) where both views see well.
    difference: Option<f32>,
    direction: Vec3,
}

impl Views<'_> {
    fn cameras(&self) -> [Vec3; 2] {
        [Vec3::Z, Rotation::yaw_degrees(self.angle as f32).apply(Vec3::Z)]
    }

    fn blend(&self, d: Option<Direction>) -> Blend {
        let Some(d) = d else {
            return Blend { value: [0.0; 3], weights: [0.0; 2], difference: None, direction: Vec3::ZERO };
        };
        let cameras = self.cameras();
        let views = [self.a, self.b];
        let weights: [f32; 2] =
            std::array::from_fn(|k| views[k].reliability(d) * cone_ramp(d, cameras[k], self.cone));
        let values = [self.a.radiance(d), self.b.radiance(d)];
        let total = weights[0] + weights[1];
        let value = if total > 0.0 {
            std::array::from_fn(|c| (weights[0] * values[0][c] + weights[1] * values[1][c]) / total)
        } else {
            // Inside both cones: the more reliable view alone.
            values[usize::from(views[1].reliability(d) > views[0].reliability(d))]
        };
        let difference = (weights[0] >= SEEN_WELL && weights[1] >= SEEN_WELL).then(|| {
            let (la, lb) = (luminance(values[0]).max(0.0), luminance(values[1]).max(0.0));
            (la - lb).abs() / (la + lb).max(1e-12)
        });
        Blend { value, weights, difference, direction: d.vec() }
    }
}

/// The weight past which a view sees a direction well (n·v = 0.5: 120° from its camera).
/// Disagreement is judged only where both do: near a rim, resampling alone differs.
const SEEN_WELL: f32 = 0.5;

/// 0 within `cone` degrees of the camera, rising to 1 at 1.5 times it.
fn cone_ramp(d: Direction, camera: Vec3, cone: f32) -> f32 {
    let angle = d.vec().dot(camera).clamp(-1.0, 1.0).acos().to_degrees();
    ((angle - cone) / (0.5 * cone).max(1e-3)).clamp(0.0, 1.0)
}

fn weight_shares(blended: &[Blend], solid: &[f64]) -> [f64; 2] {
    let mut sums = [0.0f64; 2];
    for (b, s) in blended.iter().zip(solid) {
        for k in 0..2 {
            sums[k] += f64::from(b.weights[k]) * s;
        }
    }
    let total = (sums[0] + sums[1]).max(1e-30);
    sums.map(|v| v / total)
}

/// Where the views disagree by more than their noise.
fn disagreement(blended: &[Blend], solid: &[f64]) -> Disagreement {
    let mut differences: Vec<f32> = blended.iter().filter_map(|b| b.difference).collect();
    if differences.is_empty() {
        return Disagreement { threshold: 0.05, share: 0.0, toward: None, median: 0.0 };
    }
    differences.sort_by(f32::total_cmp);
    let median = f64::from(differences[differences.len() / 2]);
    let threshold = (3.0 * median).max(0.05);
    let (mut area, mut toward) = (0.0f64, Vec3::ZERO);
    for (b, s) in blended.iter().zip(solid) {
        if b.difference.is_some_and(|d| f64::from(d) > threshold) {
            area += s;
            toward += b.direction * *s as f32;
        }
    }
    let toward = (area > 0.0).then(|| toward.normalize_or_zero().to_array());
    Disagreement { threshold, share: area / (4.0 * std::f64::consts::PI), toward, median }
}

/// The angle within `options.refine` degrees of `angle` where the views differ least where
/// both see: a scan in whole degrees, then golden-section steps to a hundredth of a degree, on
/// a coarse grid of directions. Angles closer than the camera cones allow are not considered.
/// Also whether the angle found is at the edge of what was searched.
fn refine_angle(a: &Probe, b: &HdrImage, angle: f64, options: &BallsOptions) -> Result<(f64, bool)> {
    let grid = Probe::new(HdrImage::filled(128, 64, [0.0; 3]), Mapping::LatLong, Rotation::IDENTITY)?;
    let directions: Vec<Direction> =
        (0..128 * 64).filter_map(|i| grid.pixel_direction(i % 128, i / 128)).collect();
    let cost = |t: f64| -> Result<f64> {
        if !far_enough(t, options) {
            return Ok(f64::INFINITY);
        }
        let view_b = Probe::new(b.clone(), Mapping::MirrorBall, Rotation::yaw_degrees(t as f32))?;
        let views = Views { a, b: &view_b, angle: t, cone: options.camera_cone };
        let diffs: Vec<f32> =
            directions.par_iter().filter_map(|d| views.blend(Some(*d)).difference).collect();
        // Capped, so that a person in one view does not steer the angle.
        Ok(diffs.iter().map(|d| f64::from(d.min(0.3))).sum::<f64>() / diffs.len().max(1) as f64)
    };
    let span = options.refine;
    let mut best = (f64::INFINITY, angle);
    let mut t = angle - span;
    while t <= angle + span + 1e-9 {
        let c = cost(t)?;
        if c < best.0 {
            best = (c, t);
        }
        t += 1.0;
    }
    let (mut lo, mut hi) = ((best.1 - 1.0).max(angle - span), (best.1 + 1.0).min(angle + span));
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    while hi - lo > 0.01 {
        let (m1, m2) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
        if cost(m1)? < cost(m2)? {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    // The last step may end a hair inside the cones' limit, where the scan's angle is not.
    let found = if far_enough(0.5 * (lo + hi), options) { 0.5 * (lo + hi) } else { best.1 };
    let edge =
        (found - angle).abs() > span - 0.5 || separation(found) < 2.0 * f64::from(options.camera_cone) + 0.5;
    Ok((found, edge))
}
