//! Radiance onto the SH basis: from pixel sources, or exactly from a lat-long probe's moments.

use std::f64::consts::PI;

use relume_probe::mapping::latlong;

use super::{K0, K1, K2, K20, K22, MAX_ORDER, coefficient_count, eval_basis};
use crate::Rgb;
use crate::samples::PixelSource;

/// Projects radiance onto the SH basis up to `order`: L_lm = Σ L_i Y_lm(d_i) Ω_i.
pub fn project(source: &PixelSource, order: usize) -> Vec<Rgb<f64>> {
    use relume_probe::par::prelude::*;
    let n = coefficient_count(order);
    let chunk = 4096;
    let partials: Vec<Vec<[f64; 3]>> = (0..source.len().div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let mut acc = vec![[0.0f64; 3]; n];
            let mut y = vec![0.0f64; n];
            for i in c * chunk..((c + 1) * chunk).min(source.len()) {
                let (d, omega, l) = (source.direction[i], source.solid_angle[i] as f64, source.radiance[i]);
                eval_basis(order, d[0] as f64, d[1] as f64, d[2] as f64, &mut y);
                accumulate(&mut acc, &y, omega, l);
            }
            acc
        })
        .collect();
    sum_in_order(partials, n)
}

/// acc_k += basis_k · weight · L for every coefficient k.
fn accumulate(acc: &mut [Rgb<f64>], basis: &[f64], weight: f64, l: Rgb<f32>) {
    for (a, y) in acc.iter_mut().zip(basis) {
        let w = y * weight;
        for ch in 0..3 {
            a[ch] += w * l[ch] as f64;
        }
    }
}

/// Sums per-chunk coefficients in chunk order, so the result does not depend on the thread count.
fn sum_in_order(partials: Vec<Vec<Rgb<f64>>>, n: usize) -> Vec<Rgb<f64>> {
    let mut total = vec![[0.0f64; 3]; n];
    for p in partials {
        for (t, v) in total.iter_mut().zip(&p) {
            for ch in 0..3 {
                t[ch] += v[ch];
            }
        }
    }
    total
}

/// Projects a probe onto the SH basis up to `order`, straight from its pixels.
///
/// Lat-long probes at order ≤ 2 are projected exactly: every basis function of order ≤ 2 is a
/// polynomial of degree ≤ 2 in (x, y, z), and each pixel's integrals of 1, l and l lᵀ over its
/// θ and φ ranges have closed forms. The sums Σ L·Ω, Σ L·V and Σ L·M are rotated into the world
/// once at the end (V → R V, M → R M Rᵀ). Higher orders use pixel-centre directions with exact
/// solid angles (an O(h²) midpoint rule); other mappings go through [`PixelSource`].
pub fn project_probe(probe: &relume_probe::Probe, order: usize) -> Result<Vec<Rgb<f64>>, crate::Error> {
    let g = probe.geometry();
    if order > MAX_ORDER {
        return Err(crate::Error::parameter("order", format!("SH order {order} is more than {MAX_ORDER}")));
    }
    if g.mapping() != relume_probe::Mapping::LatLong {
        return Ok(project(&PixelSource::from_probe(probe, 0)?, order));
    }
    if order <= 2 {
        return Ok(moments_to_sh(&latlong_moments(probe), probe.world_from_probe().matrix(), order));
    }
    Ok(project_latlong_centres(probe, order))
}

/// Lat-long projection at pixel centres with exact row solid angles.
fn project_latlong_centres(probe: &relume_probe::Probe, order: usize) -> Vec<Rgb<f64>> {
    use relume_probe::par::prelude::*;
    let (w, h) = (probe.image().width(), probe.image().height());
    let image = probe.image();
    let rotation = probe.world_from_probe().matrix();
    let identity = rotation == glam::Mat3::IDENTITY;
    let n = coefficient_count(order);
    // Pixel-centre directions from (sin θ, cos θ) per row and (sin φ, cos φ) per column, with
    // each row's exact solid angle per pixel.
    let rows_t: Vec<(f32, f32, f32)> = (0..h)
        .map(|y| {
            let (theta, _) = latlong::pixel_centre_angles(0, y, w, h);
            (theta.sin() as f32, theta.cos() as f32, latlong::row_solid_angle(y, w, h) as f32)
        })
        .collect();
    let cols: Vec<(f32, f32)> = (0..w)
        .map(|x| {
            let (_, phi) = latlong::pixel_centre_angles(x, 0, w, h);
            (phi.sin() as f32, phi.cos() as f32)
        })
        .collect();
    let rows: Vec<Vec<[f64; 3]>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let row = &image.pixels()[y * w..(y + 1) * w];
            let (st, ct, omega) = rows_t[y];
            let mut acc = vec![[0.0f64; 3]; n];
            let mut basis = vec![0.0f64; n];
            for (l, &(sp, cp)) in row.iter().zip(&cols) {
                let mut d = latlong::direction(st, ct, sp, cp);
                if !identity {
                    d = rotation * d;
                }
                eval_basis(order, d.x as f64, d.y as f64, d.z as f64, &mut basis);
                accumulate(&mut acc, &basis, omega as f64, *l);
            }
            acc
        })
        .collect();
    sum_in_order(rows, n)
}

/// Radiance-weighted moments of a probe, per channel, in its own frame: Σ L·Ω, Σ L·V with
/// V = ∫ l dΩ, and Σ L·M with M = ∫ l lᵀ dΩ stored as xx, yy, zz, xy, yz, xz.
type Moments = [[f64; 10]; 3];

fn latlong_moments(probe: &relume_probe::Probe) -> Moments {
    use relume_probe::par::prelude::*;
    let g = probe.geometry();
    let (w, h) = (g.width(), g.height());
    let image = probe.image();
    // Row integrals with the sin θ of dΩ: ∫ sin θ, ∫ sin²θ, ∫ cos θ sin θ, ∫ sin³θ, ∫ cos²θ sin θ,
    // ∫ sin²θ cos θ.
    let rows: Vec<[f32; 6]> = (0..h)
        .map(|y| {
            let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
            let at = |t: f64| {
                let (s, c) = t.sin_cos();
                [-c, 0.5 * (t - s * c), 0.5 * s * s, -c + c * c * c / 3.0, -c * c * c / 3.0, s * s * s / 3.0]
            };
            let (a, b) = (at(t0), at(t1));
            [0, 1, 2, 3, 4, 5].map(|k| (b[k] - a[k]) as f32)
        })
        .collect();
    // Column integrals: Δφ, ∫ sin φ, ∫ cos φ, ∫ sin²φ, ∫ cos²φ, ∫ sin φ cos φ.
    let cols: Vec<[f32; 6]> = (0..w)
        .map(|x| {
            let (p0, p1) = (2.0 * PI * x as f64 / w as f64, 2.0 * PI * (x + 1) as f64 / w as f64);
            let at = |p: f64| {
                let (s, c) = p.sin_cos();
                [p, -c, s, 0.5 * p - 0.5 * s * c, 0.5 * p + 0.5 * s * c, 0.5 * s * s]
            };
            let (a, b) = (at(p0), at(p1));
            [0, 1, 2, 3, 4, 5].map(|k| (b[k] - a[k]) as f32)
        })
        .collect();
    let per_row: Vec<Moments> = (0..h)
        .into_par_iter()
        .map(|y| {
            // Each moment is a row integral times a column integral: the row's light is summed
            // against the six column integrals, and the row integrals applied once.
            let mut by_column = [[0.0f32; 6]; 3];
            for (l, col) in image.pixels()[y * w..(y + 1) * w].iter().zip(&cols) {
                for c in 0..3 {
                    for k in 0..6 {
                        by_column[c][k] += l[c] * col[k];
                    }
                }
            }
            let [r0, rs2, rc, rs3, rc2s, rs2c] = rows[y].map(f64::from);
            by_column.map(|s| {
                let [c0, cs, cc, css, ccc, csc] = s.map(f64::from);
                // x = sin φ sin θ, y = cos θ, z = −cos φ sin θ.
                [
                    r0 * c0,
                    rs2 * cs,
                    rc * c0,
                    -rs2 * cc,
                    rs3 * css,
                    rc2s * c0,
                    rs3 * ccc,
                    rs2c * cs,
                    -rs2c * cc,
                    -rs3 * csc,
                ]
            })
        })
        .collect();
    let mut total = [[0.0f64; 10]; 3];
    for r in per_row {
        for c in 0..3 {
            for k in 0..10 {
                total[c][k] += r[c][k];
            }
        }
    }
    total
}

/// The SH coefficients of order ≤ 2 from moments in the probe's frame, rotated into the world.
fn moments_to_sh(m: &Moments, rotation: glam::Mat3, order: usize) -> Vec<Rgb<f64>> {
    let r = glam::DMat3::from_cols(
        rotation.x_axis.as_dvec3(),
        rotation.y_axis.as_dvec3(),
        rotation.z_axis.as_dvec3(),
    );
    let mut out = vec![[0.0f64; 3]; coefficient_count(order)];
    for c in 0..3 {
        let [s0, vx, vy, vz, xx, yy, zz, xy, yz, xz] = m[c];
        let v = r * glam::DVec3::new(vx, vy, vz);
        let local = glam::DMat3::from_cols_array(&[xx, xy, xz, xy, yy, yz, xz, yz, zz]);
        let world = r * local * r.transpose();
        let (wxx, wyy, wzz) = (world.x_axis.x, world.y_axis.y, world.z_axis.z);
        let (wxy, wyz, wxz) = (world.y_axis.x, world.z_axis.y, world.z_axis.x);
        // The basis functions of order ≤ 2, applied to the moments.
        let values = [
            K0 * s0,
            K1 * v.y,
            K1 * v.z,
            K1 * v.x,
            K2 * wxy,
            K2 * wyz,
            K20 * (3.0 * wzz - s0),
            K2 * wxz,
            K22 * (wxx - wyy),
        ];
        for (k, o) in out.iter_mut().enumerate() {
            o[c] = values[k];
        }
    }
    out
}
