//! The demo's generated world: two probes, a mesh with UVs and a procedural albedo.

use std::f32::consts::PI;

use glam::Vec3;
use relume_probe::{Direction, Geometry, HdrImage, Mapping};
use relume_raster::Mesh;

/// Perez et al.'s sky luminance distribution, F(θ, γ) = (1 + A e^(B / cos θ))(1 + C e^(D γ) + E cos² γ).
fn perez(c: [f32; 5], cos_theta: f32, gamma: f32) -> f32 {
    let [a, b, cc, d, e] = c;
    (1.0 + a * (b / cos_theta.max(0.01)).exp()) * (1.0 + cc * (d * gamma).exp() + e * gamma.cos().powi(2))
}

/// Preetham, Shirley and Smits (1999), "A Practical Analytic Model for Daylight": the sky's
/// xyY for turbidity `t`, sun zenith angle `theta_s`, at view zenith `cos_theta` and angle
/// `gamma` from the sun. Y in kcd/m².
fn preetham_xyy(t: f32, theta_s: f32, cos_theta: f32, gamma: f32) -> [f32; 3] {
    let y_coeffs = [
        0.1787 * t - 1.4630,
        -0.3554 * t + 0.4275,
        -0.0227 * t + 5.3251,
        0.1206 * t - 2.5771,
        -0.0670 * t + 0.3703,
    ];
    let x_coeffs = [
        -0.0193 * t - 0.2592,
        -0.0665 * t + 0.0008,
        -0.0004 * t + 0.2125,
        -0.0641 * t - 0.8989,
        -0.0033 * t + 0.0452,
    ];
    let yc_coeffs = [
        -0.0167 * t - 0.2608,
        -0.0950 * t + 0.0092,
        -0.0079 * t + 0.2102,
        -0.0441 * t - 1.6537,
        -0.0109 * t + 0.0529,
    ];
    let chi = (4.0 / 9.0 - t / 120.0) * (PI - 2.0 * theta_s);
    let y_zenith = (4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192;
    let (s, s2, s3) = (theta_s, theta_s * theta_s, theta_s * theta_s * theta_s);
    let x_zenith = t * t * (0.00166 * s3 - 0.00375 * s2 + 0.00209 * s)
        + t * (-0.02903 * s3 + 0.06377 * s2 - 0.03202 * s + 0.00394)
        + (0.11693 * s3 - 0.21196 * s2 + 0.06052 * s + 0.25886);
    let yc_zenith = t * t * (0.00275 * s3 - 0.00610 * s2 + 0.00317 * s)
        + t * (-0.04214 * s3 + 0.08970 * s2 - 0.04153 * s + 0.00516)
        + (0.15346 * s3 - 0.26756 * s2 + 0.06670 * s + 0.26688);
    let ratio = |c: [f32; 5]| perez(c, cos_theta, gamma) / perez(c, 1.0, theta_s);
    [x_zenith * ratio(x_coeffs), yc_zenith * ratio(yc_coeffs), y_zenith * ratio(y_coeffs)]
}

/// CIE xyY to linear Rec.709 RGB.
fn xyy_to_rgb([x, y, big_y]: [f32; 3]) -> [f32; 3] {
    let y = y.max(1e-6);
    let (cx, cz) = (x * big_y / y, (1.0 - x - y) * big_y / y);
    [
        (3.2406 * cx - 1.5372 * big_y - 0.4986 * cz).max(0.0),
        (-0.9689 * cx + 1.8758 * big_y + 0.0415 * cz).max(0.0),
        (0.0557 * cx - 0.2040 * big_y + 1.0570 * cz).max(0.0),
    ]
}

/// The sun's direction in the outdoor probe: 35° above the horizon, toward +X+Z.
pub fn sun_direction() -> Direction {
    let elevation = 35f32.to_radians();
    Direction::new(Vec3::new(0.6 * elevation.cos(), elevation.sin(), 0.8 * elevation.cos()))
        .unwrap_or(Direction::Y)
}

/// Probe A, outdoors: a Preetham sky of turbidity 3 in units of 10 kcd/m², a sun disc of 1.5°
/// radius that holds about 20 times the sky's irradiance on a surface facing it, and a ground of
/// albedo 0.2 lit by both.
pub fn sky(width: usize) -> HdrImage {
    let (w, h) = (width, width / 2);
    let sun = sun_direction();
    let theta_s = sun.y().acos();
    let g = Geometry::new(Mapping::LatLong, w, h).ok();
    let radius = 1.5f32.to_radians();
    // The sun's radiance: 20 × the zenith sky, spread over its small disc.
    let zenith = xyy_to_rgb(preetham_xyy(3.0, theta_s, 1.0, theta_s)).map(|c| c * 0.1);
    let sun_solid_angle = 2.0 * PI * (1.0 - radius.cos());
    let sun_radiance =
        [1.0, 0.92, 0.8].map(|c| c * 20.0 * zenith[1] * PI / sun_solid_angle / sun.y().max(0.2));
    let ground = zenith.map(|c| c * 0.2 * 1.5);
    HdrImage::from_fn(w, h, |x, y| {
        let Some(d) = g.as_ref().and_then(|g| g.pixel_direction(x, y)) else { return [0.0; 3] };
        if d.angle_to(sun) < radius {
            return sun_radiance;
        }
        if d.y() <= 0.0 {
            return ground;
        }
        let gamma = d.angle_to(sun);
        xyy_to_rgb(preetham_xyy(3.0, theta_s, d.y(), gamma)).map(|c| c * 0.1)
    })
}

/// Probe B, indoors: a dim studio with a warm key softbox, a cool fill and a white rim light.
pub fn studio(width: usize) -> HdrImage {
    let (w, h) = (width, width / 2);
    let g = Geometry::new(Mapping::LatLong, w, h).ok();
    // (direction, half-size in radians, radiance)
    let lights = [
        (Vec3::new(-0.6, 0.5, 0.6), 0.25, [9.0, 7.5, 6.0]),
        (Vec3::new(0.8, 0.1, 0.5), 0.35, [1.2, 1.6, 2.2]),
        (Vec3::new(0.1, 0.6, -0.8), 0.12, [12.0, 12.0, 12.0]),
    ];
    HdrImage::from_fn(w, h, |x, y| {
        let Some(d) = g.as_ref().and_then(|g| g.pixel_direction(x, y)) else { return [0.0; 3] };
        for (centre, half, radiance) in lights {
            let c = Direction::new(centre).unwrap_or(Direction::Y);
            if d.angle_to(c) < half {
                return radiance;
            }
        }
        if d.y() < -0.2 { [0.06, 0.055, 0.05] } else { [0.03, 0.03, 0.035] }
    })
}

/// A bumpy sphere: a UV sphere whose radius ripples, so that its normals vary on every scale.
pub fn mesh() -> Mesh {
    let mut m = relume_raster::uv_sphere(96, 192);
    for p in &mut m.positions {
        let (theta, phi) = (p.y.clamp(-1.0, 1.0).acos(), p.z.atan2(p.x));
        *p *= 1.0 + 0.06 * (6.0 * theta).sin() * (5.0 * phi).cos();
    }
    m.normals = relume_raster::smooth_normals(&m.positions, &m.triangles);
    m
}

/// Where the grey card of albedo 0.18 sits in the texture: a band of u.
pub fn grey_card(u: f32, v: f32) -> bool {
    (0.45..0.55).contains(&u) && (0.3..0.7).contains(&v)
}

/// The true albedo at (u, v): coloured tiles, thin dark stripes and the grey card.
pub fn albedo(u: f32, v: f32) -> [f32; 3] {
    if grey_card(u, v) {
        return [0.18; 3];
    }
    let tile = ((u * 12.0) as usize + (v * 6.0) as usize) % 4;
    let base = [[0.75, 0.22, 0.12], [0.2, 0.55, 0.25], [0.25, 0.35, 0.75], [0.85, 0.8, 0.65]][tile];
    let stripe = ((u * 48.0).fract() - 0.5).abs() < 0.06;
    if stripe { base.map(|c| c * 0.35) } else { base }
}
