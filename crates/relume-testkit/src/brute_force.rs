//! Irradiance by brute force, sharing no code with relume: E/π(n) = (1/π) Σ L_i max(0, n·d_i) Ω_i
//! over every pixel of a lat-long image, with d_i the pixel centre's direction in the OpenEXR
//! convention (θ = π(y + ½)/H from +Y, φ = 2π(x + ½)/W, d = (sin φ sin θ, cos θ, −cos φ sin θ))
//! and Ω_i the row's exact solid angle (2π/W)(cos θ₀ − cos θ₁). The centre rule's error is of
//! the order of a pixel's angular size squared: 1e-5 relative at 1024 × 512.

use std::f64::consts::PI;

/// E/π at each of `normals` (unit vectors) under the lat-long image `pixels` (`width × height`,
/// row-major, top row first), as raw values: negative pixels count as they are. Summed in f64
/// on all cores.
pub fn irradiance_over_pi(
    pixels: &[[f32; 3]],
    width: usize,
    height: usize,
    normals: &[[f32; 3]],
) -> Vec<[f64; 3]> {
    assert_eq!(pixels.len(), width * height, "pixels and size disagree");
    let rows: Vec<(f64, f64, f64)> = (0..height)
        .map(|y| {
            let theta = PI * (y as f64 + 0.5) / height as f64;
            let (t0, t1) = (PI * y as f64 / height as f64, PI * (y + 1) as f64 / height as f64);
            (theta.sin(), theta.cos(), 2.0 * PI / width as f64 * (t0.cos() - t1.cos()))
        })
        .collect();
    let cols: Vec<(f64, f64)> = (0..width)
        .map(|x| {
            let phi = 2.0 * PI * (x as f64 + 0.5) / width as f64;
            (phi.sin(), phi.cos())
        })
        .collect();
    let one = |n: &[f32; 3]| -> [f64; 3] {
        let (nx, ny, nz) = (n[0] as f64, n[1] as f64, n[2] as f64);
        // n·d = sin θ (nx sin φ − nz cos φ) + ny cos θ: the column part once per normal.
        let a: Vec<f64> = cols.iter().map(|(sp, cp)| nx * sp - nz * cp).collect();
        let mut total = [0.0f64; 3];
        for (y, &(st, ct, omega)) in rows.iter().enumerate() {
            let mut row = [0.0f64; 3];
            for (l, ax) in pixels[y * width..(y + 1) * width].iter().zip(&a) {
                let dot = st * ax + ny * ct;
                if dot > 0.0 {
                    for c in 0..3 {
                        row[c] += dot * l[c] as f64;
                    }
                }
            }
            for c in 0..3 {
                total[c] += row[c] * omega / PI;
            }
        }
        total
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(normals.len().max(1));
    let chunk = normals.len().div_ceil(threads.max(1)).max(1);
    std::thread::scope(|scope| {
        let parts: Vec<_> = normals
            .chunks(chunk)
            .map(|part| scope.spawn(move || part.iter().map(one).collect::<Vec<_>>()))
            .collect();
        parts.into_iter().flat_map(|h| h.join().expect("a brute-force thread panicked")).collect()
    })
}

/// The centre direction of pixel `(x, y)` of a `width × height` lat-long image (OpenEXR
/// convention), written here independently of relume's.
pub fn latlong_direction(x: usize, y: usize, width: usize, height: usize) -> [f32; 3] {
    let theta = PI * (y as f64 + 0.5) / height as f64;
    let phi = 2.0 * PI * (x as f64 + 0.5) / width as f64;
    [(phi.sin() * theta.sin()) as f32, theta.cos() as f32, (-phi.cos() * theta.sin()) as f32]
}

/// A forward render: L = ρ · E/π at every texel that has a normal, by [`irradiance_over_pi`]
/// under the lat-long `probe` (pixels, width, height); black where `normals` has none.
pub fn forward(
    albedo: &[[f32; 3]],
    normals: &[Option<[f32; 3]>],
    probe: (&[[f32; 3]], usize, usize),
) -> Vec<[f32; 3]> {
    let lit: Vec<[f32; 3]> = normals.iter().flatten().copied().collect();
    let e = irradiance_over_pi(probe.0, probe.1, probe.2, &lit);
    let mut e = e.into_iter();
    albedo
        .iter()
        .zip(normals)
        .map(|(a, n)| match (n, n.and_then(|_| e.next())) {
            (Some(_), Some(e)) => [0, 1, 2].map(|c| a[c] * e[c] as f32),
            _ => [0.0; 3],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_sky_gives_its_radiance_and_an_upper_hemisphere_gives_the_closed_form() {
        let (w, h) = (256, 128);
        let constant = vec![[2.0f32, 1.0, 0.5]; w * h];
        let n = [[0.0f32, 1.0, 0.0], [0.6, 0.0, 0.8], [0.0, -1.0, 0.0]];
        for e in irradiance_over_pi(&constant, w, h, &n) {
            assert!((e[0] - 2.0).abs() < 1e-3 && (e[2] - 0.5).abs() < 1e-3, "{e:?}");
        }
        // Radiance 1 above the horizon: E/π = (1 + n_y)/2.
        let upper: Vec<[f32; 3]> =
            (0..w * h).map(|i| if i / w < h / 2 { [1.0; 3] } else { [0.0; 3] }).collect();
        for (e, n) in irradiance_over_pi(&upper, w, h, &n).iter().zip(&n) {
            let want = (1.0 + n[1] as f64) / 2.0;
            assert!((e[1] - want).abs() < 2e-3, "{e:?} vs {want}");
        }
        let d = latlong_direction(w / 4, h / 2, w, h);
        assert!(d[0] > 0.99, "u = 0.25 looks toward +X: {d:?}");
        // One bright pixel at the centre, +Z: it lights a +Z normal fully and a −Z normal not at all.
        let mut dot = vec![[0.0f32; 3]; w * h];
        dot[(h / 2) * w + w / 2] = [1000.0; 3];
        let e = irradiance_over_pi(&dot, w, h, &[[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]]);
        assert!(e[0][0] > 0.01 && e[1][0] == 0.0 && e[2][0] < 0.01 * e[0][0], "{e:?}");
    }
}
