//! `relume probe find-ball` and `relume probe merge-balls`: light probes from photos of a
//! mirror ball.

use std::path::Path;

use anyhow::{Result, bail};
use relume_capture::{BallsOptions, MergedBalls};
use relume_probe::HdrImage;
use relume_probe::io::{self, WriteOptions};
use serde::Serialize;

use crate::args::{FindBallArgs, MergeBallsArgs};
use crate::inputs;
use crate::outputs::{Kind, Outputs};
use crate::report::{print, show_warnings};
use crate::values::Crop;

/// `relume probe find-ball --json`.
#[derive(Serialize)]
struct BallReport {
    file: String,
    centre: [f64; 2],
    radius: f64,
    /// X,Y,W,H, as `--ball-crop` takes it.
    ball_crop: String,
    /// The share of the rim that shows as an edge.
    support: f64,
    rim_points: usize,
}

fn read_photo(path: &Path, images: &crate::args::ImageInput) -> Result<HdrImage> {
    Ok(io::read_image(path, &inputs::read_options(images))?.image)
}

/// The `--ball-crop` text for a square.
fn crop_text(square: [f64; 4]) -> String {
    format!("{:.2},{:.2},{:.2},{:.2}", square[0], square[1], square[2], square[3])
}

/// `relume probe find-ball`
pub fn find(args: &FindBallArgs) -> Result<()> {
    let photo = read_photo(&args.photo, &args.images)?;
    photo.check_finite(&args.photo.display().to_string())?;
    let found = relume_capture::find_ball(&photo, &args.photo.display().to_string())?;
    let c = found.circle;
    let report = BallReport {
        file: args.photo.display().to_string(),
        centre: [c.x, c.y],
        radius: c.radius,
        ball_crop: crop_text(c.square()),
        support: found.support,
        rim_points: found.points,
    };
    if args.json {
        return Ok(print(&serde_json::to_string_pretty(&report)?)?);
    }
    let lines = [
        format!("file:        {}", report.file),
        format!("centre:      {:.2}, {:.2} (pixels from the top-left corner)", c.x, c.y),
        format!("radius:      {:.2}", c.radius),
        format!("ball crop:   --ball-crop {}", report.ball_crop),
        format!(
            "rim:         {:.0}% of it seen as an edge, {} points fitted",
            100.0 * found.support,
            found.points
        ),
    ];
    Ok(print(&lines.join("\n"))?)
}

/// `relume probe merge-balls --report`.
#[derive(Serialize)]
struct MergeBallsReport {
    output: String,
    width: usize,
    angle: f64,
    refined: bool,
    /// Each view's share of the blending weight over the sphere.
    shares: [f64; 2],
    disagreement_share: f64,
    disagreement_threshold: f64,
    disagreement_toward: Option<[f32; 3]>,
    median_difference: f64,
    warnings: Vec<String>,
}

/// `relume probe merge-balls`
pub fn merge(args: &MergeBallsArgs) -> Result<()> {
    let crops: [Option<Crop>; 2] = match args.ball_crop.as_slice() {
        [] => [None, None],
        [c] => [Some(*c), Some(*c)],
        [a, b] => [Some(*a), Some(*b)],
        _ => bail!(
            "--ball-crop: give it once for both views or twice (A's, then B's), not {} times",
            args.ball_crop.len()
        ),
    };
    let mut planned = vec![(args.output.as_path(), Kind::Hdr)];
    planned.extend(args.report.report.iter().map(|p| (p.as_path(), Kind::Other)));
    let outputs = Outputs::plan(&planned, &[args.a.clone(), args.b.clone()])?;
    let view = |path: &Path, crop: Option<Crop>| -> Result<HdrImage> {
        let photo = read_photo(path, &args.images)?;
        photo.check_finite(&path.display().to_string())?;
        let ball = match crop {
            Some(c) => inputs::ball_crop(&photo, c, path)?,
            None => photo,
        };
        if ball.width() != ball.height() {
            bail!(
                "{}: the ball is {}x{}, not square; give --ball-crop",
                path.display(),
                ball.width(),
                ball.height()
            );
        }
        Ok(ball)
    };
    let (a, b) = (view(&args.a, crops[0])?, view(&args.b, crops[1])?);
    let width =
        args.size.unwrap_or_else(|| (2 * a.width().max(b.width())).next_multiple_of(2).clamp(64, 8192));
    let options = BallsOptions { width, camera_cone: args.camera_cone, refine: f64::from(args.refine_angle) };
    let merged = relume_capture::merge_balls(&a, &b, f64::from(args.angle), &options)?;
    let write = WriteOptions {
        pixel_type: args.pixel_type.unwrap_or_default().into(),
        mapping: Some(relume_probe::Mapping::LatLong),
        ..WriteOptions::default()
    };
    outputs.write_image(&args.output, merged.probe.image(), &write)?;
    let report = balls_report(args, width, &merged);
    if let Some(path) = &args.report.report {
        outputs.write_json(path, &report)?;
    }
    outputs.commit()?;
    print_merge(&report);
    Ok(())
}

fn balls_report(args: &MergeBallsArgs, width: usize, merged: &MergedBalls) -> MergeBallsReport {
    let d = merged.disagreement;
    MergeBallsReport {
        output: args.output.display().to_string(),
        width,
        angle: merged.angle,
        refined: args.refine_angle > 0.0,
        shares: merged.shares,
        disagreement_share: d.share,
        disagreement_threshold: d.threshold,
        disagreement_toward: d.toward,
        median_difference: d.median,
        warnings: merge_warnings(args, merged),
    }
}

/// The share of the sphere where the views disagree past which it is worth a warning: a
/// person near the ball covers about 0.75%, and edges that the two views' resamplings blur
/// differently make 0.1% on a sky with a sharp sun.
const DISAGREEMENT_WORTH_A_WARNING: f64 = 0.005;

/// The median difference between the views past which they are not one scene alike exposed:
/// in the CLI's test, two views of one sky differ by 0.01% at the median, and with one of them
/// a stop brighter by 33%.
const MEDIAN_WORTH_A_WARNING: f64 = 0.1;

/// Where and how much the views disagree, and a refined angle that the search's edge stopped.
fn merge_warnings(args: &MergeBallsArgs, merged: &MergedBalls) -> Vec<String> {
    let d = merged.disagreement;
    let mut warnings = crate::outputs::unused_output_flags(&[&args.output], None, args.pixel_type);
    if merged.at_search_edge {
        warnings.push(format!(
            "the refined angle, {:.2}°, lies at the edge of the search ({}° ± {}°, and no closer than twice the camera cone, {}°): the views may agree best beyond it; check --angle, or widen --refine-angle",
            merged.angle,
            args.angle,
            args.refine_angle,
            2.0 * args.camera_cone
        ));
    }
    if d.median > MEDIAN_WORTH_A_WARNING {
        warnings.push(format!(
            "the views differ by {:.1}% at the median where both see well: photos exposed differently (scale one to match), or a wrong --angle",
            100.0 * d.median
        ));
    }
    if let Some(t) = d.toward.filter(|_| d.share >= DISAGREEMENT_WORTH_A_WARNING) {
        warnings.push(format!(
            "the views disagree by more than {:.0}% over {:.1}% of the sphere, centred toward ({:.2}, {:.2}, {:.2}): a person, a moved object, or a wrong --angle (--refine-angle searches for it)",
            100.0 * d.threshold,
            100.0 * d.share,
            t[0],
            t[1],
            t[2]
        ));
    }
    warnings
}

fn print_merge(r: &MergeBallsReport) {
    let angle = if r.refined { format!("{:.2}° (refined)", r.angle) } else { format!("{:.2}°", r.angle) };
    say!(
        "relume: wrote {} (lat-long {}x{}); views {angle} apart, weighted {:.0}% A, {:.0}% B; they differ by {:.1}% at the median",
        r.output,
        r.width,
        r.width / 2,
        100.0 * r.shares[0],
        100.0 * r.shares[1],
        100.0 * r.median_difference
    );
    show_warnings(&r.warnings);
}
