//! The speed–accuracy chart drawn from `docs/speed-accuracy.json`: one line per method through
//! its parameter sweep, at the median over the probes with the spread as whiskers, cut to each
//! method's Pareto front; probes without a sun and with one on two panels; the tolerance line;
//! auto's choice for each probe; the peers of `docs/peers.json` as labelled points. Exact
//! quadrature at level 0 is the reference every error is measured against, so it has no point.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde_json::Value;

/// The tolerance auto meets by default.
const TOLERANCE: f64 = 0.01;
/// Errors below this are drawn on it (exact at level 0 is the reference, error 0).
const FLOOR: f64 = 1e-5;

/// A method's line: its label without the swept parameter, and its colour.
fn line_of(label: &str) -> Option<(String, RGBColor)> {
    let words: Vec<&str> = label.split(' ').collect();
    let (family, rest) = words.split_first()?;
    let swept = match *family {
        "sh" => "order=",
        "mc" => "samples=",
        "exact" => "level=",
        "hybrid" => "remainder=",
        _ => return None,
    };
    let kept: Vec<&str> = rest.iter().copied().filter(|w| !w.starts_with(swept)).collect();
    let key = [*family].into_iter().chain(kept.iter().copied()).collect::<Vec<_>>().join(" ");
    let colour = match key.as_str() {
        "sh window=none" => RGBColor(20, 60, 200),
        "sh window=hann" => RGBColor(90, 140, 255),
        "sh window=lanczos" => RGBColor(0, 170, 210),
        "sh window=gauss" => RGBColor(130, 90, 210),
        "mc sampling=cosine lookup=point" => RGBColor(235, 130, 0),
        "mc sampling=cosine lookup=filtered" => RGBColor(200, 170, 0),
        "mc sampling=mis lookup=point" => RGBColor(170, 60, 0),
        k if k.starts_with("hybrid") => RGBColor(0, 150, 60),
        _ => RGBColor(30, 30, 30),
    };
    Some((key, colour))
}

/// One setting of a method over a panel's probes: median time, median error, and the error's
/// range.
#[derive(Clone, Copy)]
struct Point {
    time: f64,
    error: f64,
    low: f64,
    high: f64,
}

/// An error as a percentage with as many decimals as its decade needs: 10%, 1%, 0.01%.
fn percent(v: &f64) -> String {
    let p = (v * 100.0 * 1e6).round() / 1e6;
    let decimals = (-p.log10().floor()).max(0.0) as usize;
    format!("{p:.decimals$}%")
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn get(r: &Value, k: &str) -> f64 {
    r[k].as_f64().unwrap_or(f64::NAN)
}

/// Each line's points on the panel of probes with (`sun`) or without a sun, cut to the
/// method's Pareto front: faster points only where they are also more accurate.
fn lines(rows: &[Value], sun: bool) -> BTreeMap<String, (RGBColor, Vec<Point>)> {
    let mut settings: BTreeMap<(String, String), (RGBColor, Vec<&Value>)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r["sun"].as_bool() == Some(sun)) {
        let label = r["label"].as_str().unwrap_or("");
        // Exact quadrature at level 0 is the reference itself: no error to draw.
        if label == "exact level=0" {
            continue;
        }
        if let Some((key, colour)) = line_of(label) {
            settings.entry((key, label.to_string())).or_insert((colour, Vec::new())).1.push(r);
        }
    }
    let mut out: BTreeMap<String, (RGBColor, Vec<Point>)> = BTreeMap::new();
    for ((key, _), (colour, rs)) in settings {
        let errors: Vec<f64> = rs.iter().map(|r| get(r, "rel_max").max(FLOOR)).collect();
        let point = Point {
            time: median(rs.iter().map(|r| get(r, "time_ms")).collect()),
            error: median(errors.clone()),
            low: errors.iter().copied().fold(f64::INFINITY, f64::min),
            high: errors.iter().copied().fold(0.0, f64::max),
        };
        out.entry(key).or_insert((colour, Vec::new())).1.push(point);
    }
    for (_, points) in out.values_mut() {
        points.sort_by(|a, b| a.time.total_cmp(&b.time));
        let mut best = f64::INFINITY;
        points.retain(|p| {
            let keep = p.error < best;
            best = best.min(p.error);
            keep
        });
    }
    out
}

/// Draws both panels into `path`.
pub fn plot(rows: &[Value], peers: &[Value], path: &Path) -> Result<()> {
    let root = SVGBackend::new(path, (1400, 720)).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(40);
    title.draw_text(
        "relume prefilter: in-process time (build + 2048 normals) against max relative error, 6 Poly Haven probes",
        &("sans-serif", 20).into_text_style(&title),
        (20, 12),
    )?;
    let panels = body.split_evenly((1, 2));
    let (tmin, tmax) = rows
        .iter()
        .map(|r| get(r, "time_ms"))
        .fold((f64::INFINITY, 0.0f64), |(a, b), t| (a.min(t), b.max(t)));
    let range = (tmin * 0.6, tmax.max(300.0) * 1.6);
    panel(&panels[0], rows, peers, false, range)?;
    panel(&panels[1], rows, peers, true, range)?;
    root.present()?;
    Ok(())
}

fn panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    rows: &[Value],
    peers: &[Value],
    sun: bool,
    (t0, t1): (f64, f64),
) -> Result<()> {
    let caption = if sun {
        "with a sun (venice_sunset)"
    } else {
        "no sun (5 probes: median, whiskers from the best to the worst probe)"
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(62)
        // Two decades below the data hold the legend.
        .build_cartesian_2d((t0..t1).log_scale(), ((FLOOR / 100.0)..20.0f64).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("milliseconds (log)")
        .y_desc("max relative error (log)")
        .y_label_formatter(&percent)
        .draw()?;
    for (key, (colour, points)) in lines(rows, sun) {
        let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.time, p.error)).collect();
        chart
            .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(2)))?
            .label(key)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
        chart.draw_series(xy.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
        chart.draw_series(
            points
                .iter()
                .filter(|p| p.high > p.low)
                .map(|p| PathElement::new(vec![(p.time, p.low), (p.time, p.high)], colour.mix(0.5))),
        )?;
    }
    chart.draw_series(LineSeries::new(vec![(t0, TOLERANCE), (t1, TOLERANCE)], BLACK.mix(0.5)))?;
    chart.draw_series(std::iter::once(Text::new(
        "tolerance 1% (auto's default)",
        (t0 * 1.1, TOLERANCE * 1.25),
        ("sans-serif", 13),
    )))?;
    let autos: Vec<&Value> = rows
        .iter()
        .filter(|r| r["sun"].as_bool() == Some(sun) && r["label"] == "auto tolerance=0.01")
        .collect();
    chart
        .draw_series(autos.iter().map(|r| {
            TriangleMarker::new((get(r, "time_ms"), get(r, "rel_max").max(FLOOR)), 7, RED.filled())
        }))?
        .label("auto's choice, tolerance 1%, each probe")
        .legend(|(x, y)| TriangleMarker::new((x + 9, y), 6, RED.filled()));
    for r in &autos {
        let name = r["probe"].as_str().unwrap_or("").trim_end_matches("_1k").to_string();
        let at = (get(r, "time_ms") * 1.12, get(r, "rel_max").max(FLOOR) * 0.8);
        chart.draw_series(std::iter::once(Text::new(
            name,
            at,
            ("sans-serif", 11).into_font().color(&RED),
        )))?;
    }
    draw_peers(&mut chart, peers, sun, t1)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .border_style(BLACK.mix(0.3))
        .background_style(WHITE.mix(0.9))
        .label_font(("sans-serif", 11))
        .draw()?;
    Ok(())
}

type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

/// The peers measured on this panel's probes: a point where the time is known, a tick at the
/// right edge where it is not.
fn draw_peers(chart: &mut Chart<'_, '_>, peers: &[Value], sun: bool, t1: f64) -> Result<()> {
    let purple = RGBColor(150, 0, 150);
    for p in peers.iter().filter(|p| p["sun"].as_bool() == Some(sun)) {
        let error = get(p, "rel_max");
        let name = p["name"].as_str().unwrap_or("peer").to_string();
        match p["time_ms"].as_array() {
            Some(range) => {
                let (lo, hi) = (range[0].as_f64().unwrap_or(0.0), range[1].as_f64().unwrap_or(0.0));
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(lo, error), (hi, error)],
                    purple.stroke_width(3),
                )))?;
                chart.draw_series(std::iter::once(Cross::new(
                    ((lo * hi).sqrt(), error),
                    6,
                    purple.stroke_width(2),
                )))?;
                chart.draw_series(std::iter::once(Text::new(
                    name,
                    (lo, error * 1.3),
                    ("sans-serif", 12).into_font().color(&purple),
                )))?;
            }
            None => {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(t1 / 1.4, error), (t1, error)],
                    purple.stroke_width(3),
                )))?;
                chart.draw_series(std::iter::once(Text::new(
                    name,
                    (t1 / 40.0, error * 1.3),
                    ("sans-serif", 12).into_font().color(&purple),
                )))?;
            }
        }
    }
    Ok(())
}
