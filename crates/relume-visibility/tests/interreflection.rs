//! Interreflection against an independent solution: a long V-groove under a white sky, solved
//! in its cross-section by Hottel's crossed strings (exact form factors between 2D segments),
//! and near its fold the closed form ρ·s/(1 − ρ(1 − s)), the sum of the bounces' series.

use glam::{Vec2, Vec3};
use relume_raster::{Mesh, RasterOptions, UvRaster, rasterize};
use relume_visibility::{Bounces, Lights, Mode, Occluders, Transport, Visibility, bounce, texel_visibility};

/// Half the groove's length; its faces are 1 wide, so texels in the middle half see its ends
/// over less than 3°.
const HALF_LENGTH: f32 = 20.0;

/// Two faces of width 1 hinged on the z axis at dihedral angle `phi`, their normals inward;
/// face A (y = 0) on the left half of the texture, B on the right, v across each face.
fn groove(phi: f32) -> Mesh {
    let along = Vec3::new(phi.cos(), phi.sin(), 0.0);
    let z = Vec3::new(0.0, 0.0, 2.0 * HALF_LENGTH);
    let o = Vec3::new(0.0, 0.0, -HALF_LENGTH);
    let mut m = Mesh::default();
    for (q, (a, b, u0)) in [(z, Vec3::X, 0.0), (along, z, 0.5)].into_iter().enumerate() {
        let face = a.cross(b).normalize();
        for (s, t) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            m.positions.push(o + a * s + b * t);
            m.normals.push(face);
            // u runs along the groove on both faces, v across it.
            let (along_groove, across) = if q == 0 { (s, t) } else { (t, s) };
            m.uvs.push(Vec2::new(u0 + 0.5 * along_groove, across));
        }
        let k = 4 * q as u32;
        m.triangles.extend([[k, k + 1, k + 2], [k, k + 2, k + 3]]);
    }
    m
}

/// The groove's radiance and sky share against distance from the fold, by Hottel's crossed
/// strings on `m` segments per face, sky radiance 1: L_i = ρ(s_i + Σ_j F_ij L_j), s_i = 1 − Σ_j F_ij.
fn crossed_strings(phi: f64, rho: f64, m: usize) -> (Vec<f64>, Vec<f64>) {
    let a = |t: f64| [t, 0.0];
    let b = |t: f64| [t * phi.cos(), t * phi.sin()];
    let d = |p: [f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    let t = |k: usize| k as f64 / m as f64;
    let form: Vec<Vec<f64>> = (0..m)
        .map(|i| {
            (0..m)
                .map(|j| {
                    let crossed = d(a(t(i)), b(t(j + 1))) + d(a(t(i + 1)), b(t(j)));
                    let uncrossed = d(a(t(i)), b(t(j))) + d(a(t(i + 1)), b(t(j + 1)));
                    (crossed - uncrossed) / (2.0 / m as f64)
                })
                .collect()
        })
        .collect();
    let sky: Vec<f64> = form.iter().map(|row| 1.0 - row.iter().sum::<f64>()).collect();
    let mut l = vec![0.0; m];
    for _ in 0..400 {
        l = (0..m)
            .map(|i| rho * (sky[i] + form[i].iter().zip(&l).map(|(f, v)| f * v).sum::<f64>()))
            .collect();
    }
    (l, sky)
}

/// The reference at distance `t` from the fold, linear between segment centres.
fn at(reference: &[f64], t: f64) -> f64 {
    let m = reference.len();
    let x = (t * m as f64 - 0.5).clamp(0.0, (m - 1) as f64);
    let k = (x.floor() as usize).min(m - 2);
    reference[k] + (reference[k + 1] - reference[k]) * (x - k as f64)
}

struct Scene {
    raster: UvRaster,
    visibility: Visibility,
    transport: Transport,
}

fn scene(phi: f32, size: usize) -> Scene {
    let mesh = groove(phi);
    let raster = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(size, size) }).unwrap();
    let occluders = Occluders::new(&mesh).unwrap();
    // 2048 cells of 5.6°: the sky's edge through them moves E_vis by well under 1% on average.
    let lights = Lights::uniform_at(64).unwrap();
    let visibility = texel_visibility(&occluders, &mesh, &raster, &lights, Mode::On);
    let transport = Transport::new(&occluders, &mesh, &raster, &visibility);
    Scene { raster, visibility, transport }
}

/// The texels in the middle half of the groove, with their distance from the fold.
fn middle(s: &Scene) -> Vec<(usize, f64)> {
    (0..s.raster.texels())
        .filter(|&i| s.raster.is_covered(i))
        .filter_map(|i| {
            let p = Vec3::from(s.raster.position[i]);
            (p.z.abs() < 0.5 * HALF_LENGTH).then(|| (i, Vec2::new(p.x, p.y).length() as f64))
        })
        .collect()
}

/// Direct light under the white sky: ρ·E_vis/π, with E(n)/π = 1.
fn direct(s: &Scene, rho: f32) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let albedo: Vec<[f32; 3]> =
        (0..s.raster.texels()).map(|i| if s.raster.is_covered(i) { [rho; 3] } else { [0.0; 3] }).collect();
    let direct = (0..albedo.len())
        .map(|i| [0, 1, 2].map(|c| albedo[i][c] * (1.0 - s.visibility.blocked[i][c])))
        .collect();
    (albedo, direct)
}

#[test]
fn a_relit_groove_converges_to_the_crossed_strings_solution_and_near_its_fold_to_the_closed_form() {
    for (degrees, rho) in [(90.0f32, 0.5f32), (60.0, 0.8)] {
        let s = scene(degrees.to_radians(), 64);
        let (albedo, direct) = direct(&s, rho);
        let lit = bounce(&s.transport, &albedo, &direct, Bounces::Auto);
        let reference = crossed_strings((degrees as f64).to_radians(), rho as f64, 512);
        let sky = (1.0 - (degrees as f64).to_radians().cos()) / 2.0;
        let closed = rho as f64 * sky / (1.0 - rho as f64 * (1.0 - sky));
        let texels = middle(&s);
        assert!(texels.len() > 1000, "{}", texels.len());
        let mut worst: f64 = 0.0;
        for &(i, t) in &texels {
            let got = lit.radiance[i][1] as f64;
            // The bounced light against the reference's, as a share of all the light: the
            // direct part, E_vis, has its own test against the wedge's closed form.
            let bounced = got - direct[i][1] as f64;
            let expect = at(&reference.0, t) - rho as f64 * at(&reference.1, t);
            worst = worst.max((bounced - expect).abs() / at(&reference.0, t));
        }
        // 256 gather directions above the plane place the other face's edge to about 4% of the
        // bounced light: 2.5% of all the light at ρ = 0.8, where bounces bring 60% of it.
        assert!(worst < 0.03, "φ = {degrees}°, ρ = {rho}: worst {worst}");
        // The finite faces tend to the closed form at the fold (the infinite groove's answer),
        // slowly: within 1.1% at 1/1024 of the width for ρ = 0.8...
        assert!((reference.0[0] / closed - 1.0).abs() < 0.015, "{} against {closed}", reference.0[0]);
        // ...and relume's texel nearest the fold is no further from it than they allow, plus the
        // gather directions' 3%.
        let (i, t) = *texels.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        let (got, allowed) =
            (lit.radiance[i][1] as f64, (at(&reference.0, t) - closed).abs() + 0.03 * closed);
        assert!((got - closed).abs() < allowed, "φ = {degrees}°: {got} at the fold against {closed}");
        assert!(lit.bounces <= 16 && *lit.residuals.last().unwrap() < 1e-3, "{:?}", lit.residuals);
    }
}

#[test]
fn delighting_the_crossed_strings_radiance_gives_the_albedo_back() {
    let (degrees, rho) = (75.0f32, 0.7f32);
    let s = scene(degrees.to_radians(), 64);
    let reference = crossed_strings((degrees as f64).to_radians(), rho as f64, 512);
    let mut radiance = vec![[0.0f32; 3]; s.raster.texels()];
    for i in 0..radiance.len() {
        if s.raster.is_covered(i) {
            let p = Vec3::from(s.raster.position[i]);
            radiance[i] = [at(&reference.0, Vec2::new(p.x, p.y).length() as f64) as f32; 3];
        }
    }
    let indirect = s.transport.gather(&radiance);
    let (mut sum, mut worst, texels) = (0.0f64, 0.0f64, middle(&s));
    for &(i, _) in &texels {
        let e = 1.0 - s.visibility.blocked[i][1] + indirect[i][1];
        let got = (radiance[i][1] / e) as f64;
        sum += got;
        worst = worst.max((got / rho as f64 - 1.0).abs());
    }
    let mean = sum / texels.len() as f64;
    assert!((mean / rho as f64 - 1.0).abs() < 0.01, "mean albedo {mean} against {rho}");
    assert!(worst < 0.03, "worst {worst}");
    // Without the light the groove throws on itself, the fold's albedo comes out far too high.
    let nearest = texels.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap().0;
    let paper = radiance[nearest][1] / (1.0 - s.visibility.blocked[nearest][1]);
    assert!(paper > 1.5 * rho, "{paper}");
}

#[test]
fn each_bounce_shrinks_the_residual_by_at_least_rho_times_the_share_the_groove_sees_of_itself() {
    let (degrees, rho) = (60.0f32, 0.9f32);
    let s = scene(degrees.to_radians(), 32);
    let (albedo, direct) = direct(&s, rho);
    let lit = bounce(&s.transport, &albedo, &direct, Bounces::Fixed(8));
    let sees_itself = (1.0 + (degrees as f64).to_radians().cos()) / 2.0;
    let bound = rho as f64 * sees_itself;
    for pair in lit.residuals.windows(2) {
        let ratio = pair[1] as f64 / pair[0] as f64;
        // 2% for the ratio's own normalisation by the radiance, which grows each bounce.
        assert!(ratio <= bound * 1.02, "ratio {ratio} above {bound}: {:?}", lit.residuals);
    }
    assert_eq!(lit.bounces, 8);
}

#[test]
fn a_black_face_throws_exactly_no_light_on_the_other() {
    let s = scene(1.2, 32);
    // Face A (the left half of the texture) at ρ = 0.5, face B black.
    let (mut albedo, _) = direct(&s, 0.5);
    for (i, a) in albedo.iter_mut().enumerate() {
        if i % 32 >= 16 {
            *a = [0.0; 3];
        }
    }
    let direct: Vec<[f32; 3]> = (0..albedo.len())
        .map(|i| [0, 1, 2].map(|c| albedo[i][c] * (1.0 - s.visibility.blocked[i][c])))
        .collect();
    let lit = bounce(&s.transport, &albedo, &direct, Bounces::Fixed(3));
    assert!(s.transport.stats.front_hits > 0);
    for i in 0..albedo.len() {
        if i % 32 < 16 {
            assert_eq!((lit.radiance[i], lit.indirect[i]), (direct[i], [0.0; 3]), "texel {i}");
        } else {
            assert_eq!(lit.radiance[i], [0.0; 3], "texel {i}");
        }
    }
    // Zero bounces is direct light only.
    let (albedo, direct) = self::direct(&s, 0.5);
    let none = bounce(&s.transport, &albedo, &direct, Bounces::Fixed(0));
    assert_eq!((none.radiance, none.bounces), (direct, 0));
}
