//! The renderer against closed forms, the lat-long convention, analytic projection and depth.

use glam::{Vec2, Vec3};
use relume_prefilter::{Method, Window, build};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
use relume_raster::{Mesh, RasterOptions, rasterize, uv_sphere};
use relume_render::{
    Background, Camera, MipMap, Part, RenderOptions, Surface, contains, relight_texture, render, render_parts,
};

fn constant_probe(l: [f32; 3]) -> Probe {
    Probe::new(HdrImage::filled(64, 32, l), Mapping::LatLong, Rotation::IDENTITY).unwrap()
}

fn black(width: usize, height: usize, spp: usize) -> RenderOptions {
    RenderOptions { width, height, spp, background: Background::Color([0.0; 3]) }
}

#[test]
fn a_constant_albedo_under_a_constant_probe_renders_rho_times_l() {
    let (rho, l) = ([0.2f32, 0.5, 0.8], [1.5f32, 2.0, 3.0]);
    let probe = constant_probe(l);
    let e = build(&probe, &Method::Sh { order: 2, window: Window::None }).unwrap();
    let albedo = MipMap::new(&HdrImage::filled(16, 16, rho));
    let camera = Camera::look_at(Vec3::new(0.3, 0.5, 3.5), Vec3::ZERO, Vec3::Y, 45.0).unwrap();
    let surface = Surface::Relit { albedo: &albedo, irradiance: e.as_ref() };
    let film = render(&uv_sphere(32, 64), &camera, &surface, &probe, &black(64, 48, 4)).unwrap();
    let mut object = 0;
    for (p, c) in film.image.pixels().iter().zip(&film.coverage) {
        if *c == 1.0 {
            object += 1;
            for k in 0..3 {
                assert!((p[k] - rho[k] * l[k]).abs() < 1e-3 * l[k], "{p:?}");
            }
        } else if *c == 0.0 {
            assert_eq!(*p, [0.0; 3]);
        }
    }
    assert!(object > 500, "{object} object pixels");
}

#[test]
fn the_centre_background_pixel_sees_the_probe_along_the_view_direction() {
    // A lat-long probe whose pixel (x, y) holds (x, y, 1). By the OpenEXR convention the image
    // centre, between pixels 31 | 32 and 15 | 16 of a 64 × 32 map, looks toward +Z.
    let image = HdrImage::from_fn(64, 32, |x, y| [x as f32, y as f32, 1.0]);
    let probe = Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let e = build(&probe, &Method::Sh { order: 1, window: Window::None }).unwrap();
    let albedo = MipMap::new(&HdrImage::filled(4, 4, [0.5; 3]));
    // Far from the small sphere, looking toward +Z past it.
    let camera =
        Camera::look_at(Vec3::new(0.0, 0.0, -10.0), Vec3::new(0.0, 0.0, -9.0), Vec3::Y, 30.0).unwrap();
    let options = RenderOptions { background: Background::Probe, ..black(33, 33, 4) };
    let mut mesh = uv_sphere(8, 16);
    for p in &mut mesh.positions {
        *p = *p * 0.1 + Vec3::new(5.0, 0.0, 0.0);
    }
    let surface = Surface::Relit { albedo: &albedo, irradiance: e.as_ref() };
    let film = render(&mesh, &camera, &surface, &probe, &options).unwrap();
    let centre = film.image.get(16, 16);
    assert!((centre[0] - 31.5).abs() < 1e-3 && (centre[1] - 15.5).abs() < 1e-3, "{centre:?}");
}

/// A plane y = 0 from x = −1..1, z = −40..1, with u = (x + 1)/2 and v = (1 − z)/41.
fn ground() -> Mesh {
    Mesh {
        positions: vec![
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, -40.0),
            Vec3::new(-1.0, 0.0, -40.0),
        ],
        normals: vec![Vec3::Y; 4],
        uvs: vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Mesh::default()
    }
}

fn checker(u: f32, v: f32) -> f32 {
    let (i, j) = ((u * 8.0).floor() as i64, (v * 41.0).floor() as i64);
    if (i + j).rem_euclid(2) == 0 { 0.8 } else { 0.2 }
}

#[test]
fn a_checker_plane_at_a_grazing_angle_matches_its_analytic_projection() {
    // 8 squares across, one per unit of depth: 256 × 1312 texels.
    let (tw, th) = (256, 1312);
    let texture = HdrImage::from_fn(tw, th, |x, y| {
        [checker((x as f32 + 0.5) / tw as f32, (y as f32 + 0.5) / th as f32); 3]
    });
    let mip = MipMap::new(&texture);
    let probe = constant_probe([1.0; 3]);
    let e = build(&probe, &Method::Sh { order: 2, window: Window::None }).unwrap();
    let eye = Vec3::new(0.0, 0.4, 2.0);
    let camera = Camera::look_at(eye, Vec3::new(0.0, 0.0, -6.0), Vec3::Y, 50.0).unwrap();
    let (w, h) = (160, 120);
    let surface = Surface::Relit { albedo: &mip, irradiance: e.as_ref() };
    let film = render(&ground(), &camera, &surface, &probe, &black(w, h, 1)).unwrap();
    let (mut compared, mut wrong) = (0, 0);
    // The analytic hit of the ray through film point (fx, fy) with y = 0, as (u, v).
    let hit = |fx: f32, fy: f32| {
        let d = camera.ray_direction(fx, fy, w, h).vec();
        (d.y < -1e-3).then(|| {
            let p = eye + d * (-eye.y / d.y);
            (p, (p.x + 1.0) / 2.0, (1.0 - p.z) / 41.0)
        })
    };
    for y in 0..h {
        for x in 0..w {
            let (cx, cy) = (x as f32 + 0.5, y as f32 + 0.5);
            let (Some((p, u, v)), Some((_, _, v_below)), Some((_, _, v_above))) =
                (hit(cx, cy), hit(cx, cy + 1.0), hit(cx, cy - 1.0))
            else {
                continue;
            };
            if p.x.abs() > 0.95 || !(-40.0..0.9).contains(&p.z) {
                continue;
            }
            // Only where a checker square spans four pixels or more: where it spans fewer, the
            // pixel really does hold several squares, and grey is the anti-aliased answer.
            if (v_above - v_below).abs() * 41.0 > 0.5 {
                continue;
            }
            // Away from checker edges by a quarter square, so that filtering cannot flip a pixel.
            let (fu, fv) = ((u * 8.0).fract(), (v * 41.0).fract());
            if !(0.25..0.75).contains(&fu) || !(0.25..0.75).contains(&fv) {
                continue;
            }
            compared += 1;
            if (film.image.get(x, y)[0] - checker(u, v)).abs() > 0.1 {
                wrong += 1;
            }
        }
    }
    // Affine (not perspective-correct) interpolation would put most squares in the wrong place.
    assert!(compared > 1000, "{compared}");
    assert!(wrong * 100 <= compared, "{wrong} of {compared} pixels differ from the analytic checker");
}

/// A square in the plane z at `z`, seen from +Z, with its own albedo region of the texture.
fn square(z: f32, v0: f32) -> Mesh {
    Mesh {
        positions: vec![
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(1.0, -1.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(-1.0, 1.0, z),
        ],
        normals: vec![Vec3::Z; 4],
        uvs: vec![Vec2::new(0.1, v0), Vec2::new(0.9, v0), Vec2::new(0.9, v0 + 0.4), Vec2::new(0.1, v0 + 0.4)],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Mesh::default()
    }
}

fn merge(a: &Mesh, b: &Mesh) -> Mesh {
    let mut m = a.clone();
    let base = m.positions.len() as u32;
    m.positions.extend(&b.positions);
    m.normals.extend(&b.normals);
    m.uvs.extend(&b.uvs);
    m.triangles.extend(b.triangles.iter().map(|t| t.map(|k| k + base)));
    m
}

#[test]
fn the_nearer_of_two_overlapping_quads_wins_whatever_their_order() {
    // Top half of the texture red, bottom half blue.
    let texture = HdrImage::from_fn(16, 16, |_, y| if y < 8 { [1.0, 0.0, 0.0] } else { [0.0, 0.0, 1.0] });
    let mip = MipMap::new(&texture);
    let probe = constant_probe([1.0; 3]);
    let e = build(&probe, &Method::Sh { order: 2, window: Window::None }).unwrap();
    let (near, far) = (square(0.0, 0.05), square(-1.0, 0.55));
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 6.0), Vec3::ZERO, Vec3::Y, 30.0).unwrap();
    let surface = Surface::Relit { albedo: &mip, irradiance: e.as_ref() };
    for mesh in [merge(&near, &far), merge(&far, &near)] {
        let film = render(&mesh, &camera, &surface, &probe, &black(48, 48, 1)).unwrap();
        let centre = film.image.get(24, 24);
        assert!(centre[0] > 0.99 && centre[2] < 0.01, "{centre:?}");
    }
}

#[test]
fn each_part_shows_its_own_surface_and_the_nearer_part_hides_the_other() {
    let l = [1.5f32, 2.0, 3.0];
    let probe = constant_probe(l);
    let e = build(&probe, &Method::Sh { order: 2, window: Window::None }).unwrap();
    let (rho, baked) = ([0.8f32, 0.1, 0.2], [0.25f32, 0.5, 0.75]);
    let (albedo, texture) =
        (MipMap::new(&HdrImage::filled(8, 8, rho)), MipMap::new(&HdrImage::filled(4, 4, baked)));
    let shifted = |z: f32, dx: f32| {
        let mut m = square(z, 0.05);
        m.positions.iter_mut().for_each(|p| p.x += dx);
        m
    };
    // The near square covers x in -1.6..0.4 at z = 0; the far one 0.2..2.2 at z = -1, behind it.
    let (near, far) = (shifted(0.0, -0.6), shifted(-1.0, 1.2));
    let near_part = Part { mesh: &near, surface: Surface::Relit { albedo: &albedo, irradiance: e.as_ref() } };
    let far_part = Part { mesh: &far, surface: Surface::Baked { texture: &texture } };
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 6.0), Vec3::ZERO, Vec3::Y, 40.0).unwrap();
    let (w, h) = (64, 48);
    let films = [[near_part, far_part], [far_part, near_part]]
        .map(|parts| render_parts(&parts, &camera, &probe, &black(w, h, 4)).unwrap());
    // Where the ray through a pixel centre meets each square, away from its edges by 0.1.
    let meets = |x: usize, y: usize, z: f32, dx: f32| {
        let d = camera.ray_direction(x as f32 + 0.5, y as f32 + 0.5, w, h).vec();
        let p = camera.eye() + d * ((z - camera.eye().z) / d.z);
        let (u, v) = ((p.x - dx).abs(), p.y.abs());
        if u < 0.9 && v < 0.9 {
            Some(true)
        } else if u > 1.1 || v > 1.1 {
            Some(false)
        } else {
            None
        }
    };
    let (mut relit, mut shown) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let expected = match (meets(x, y, 0.0, -0.6), meets(x, y, -1.0, 1.2)) {
                (Some(true), _) => [0, 1, 2].map(|c| rho[c] * l[c]),
                (Some(false), Some(true)) => baked,
                _ => continue,
            };
            relit += (expected != baked) as usize;
            shown += (expected == baked) as usize;
            for film in &films {
                let p = film.image.get(x, y);
                assert!(
                    (0..3).all(|c| (p[c] - expected[c]).abs() < 1e-3),
                    "({x}, {y}): {p:?}, not {expected:?}"
                );
            }
        }
    }
    assert!(relit > 200 && shown > 200, "{relit} relit and {shown} baked pixels compared");
}

#[test]
fn texture_space_relighting_of_a_constant_albedo_is_rho_times_l_and_grows_a_gutter() {
    let (rho, l) = ([0.25f32, 0.5, 0.75], [2.0f32; 3]);
    let probe = constant_probe(l);
    let e = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let raster =
        rasterize(&uv_sphere(16, 32), &RasterOptions { gutter: 0, ..RasterOptions::new(64, 32) }).unwrap();
    let albedo = HdrImage::filled(64, 32, rho);
    let relit = relight_texture(&raster, &albedo, None, (e.as_ref(), None, None), 4).unwrap();
    for (i, p) in relit.pixels().iter().enumerate() {
        if raster.is_covered(i) {
            for k in 0..3 {
                // Exact quadrature over a 64 × 32 probe: its horizon cuts pixels, 0.5% at worst.
                assert!((p[k] - rho[k] * l[k]).abs() < 5e-3 * l[k], "{p:?}");
            }
        }
    }
    // Emission adds; a wrong-sized albedo is refused.
    let glow = HdrImage::filled(64, 32, [0.1; 3]);
    let lit = relight_texture(&raster, &albedo, Some(&glow), (e.as_ref(), None, None), 0).unwrap();
    assert!((lit.get(32, 16)[0] - (0.5 + 0.1)).abs() < 5e-3);
    assert!(
        relight_texture(&raster, &HdrImage::filled(32, 32, rho), None, (e.as_ref(), None, None), 0).is_err()
    );
}

#[test]
fn a_turntable_orbit_turns_about_the_world_s_up_and_keeps_the_eye_s_height() {
    // Framing looks down by 15°: the film's up leans toward the view, the world's does not.
    let camera = Camera::framing(Vec3::splat(-1.0), Vec3::splat(1.0), 40.0, 1.0).unwrap();
    let (eye, d) = (camera.eye(), camera.eye().length());
    for degrees in [90.0, 180.0, 270.0] {
        let c = camera.orbit(Vec3::ZERO, degrees).unwrap();
        assert!((c.eye().y - eye.y).abs() < 1e-4 * d, "{degrees}°: {} from {eye}", c.eye());
        assert!((c.eye().length() - d).abs() < 1e-4 * d && c.forward().dot(-c.eye() / d) > 0.9999);
    }
    let half = camera.orbit(Vec3::ZERO, 180.0).unwrap();
    assert!((half.eye() - Vec3::new(-eye.x, eye.y, -eye.z)).length() < 1e-4 * d, "{}", half.eye());
    // Z up, Blender's way: a quarter turn by the right-hand rule takes +X to +Y.
    let z_up = Camera::look_at(Vec3::new(5.0, 0.0, 2.0), Vec3::ZERO, Vec3::Z, 40.0).unwrap();
    let quarter = z_up.orbit(Vec3::ZERO, 90.0).unwrap();
    assert!((quarter.eye() - Vec3::new(0.0, 5.0, 2.0)).length() < 1e-4, "{}", quarter.eye());
}

#[test]
fn bad_cameras_and_films_are_errors() {
    assert!(Camera::look_at(Vec3::Z, Vec3::Z, Vec3::Y, 40.0).is_err());
    assert!(Camera::look_at(Vec3::Y * 3.0, Vec3::ZERO, Vec3::Y, 40.0).is_err());
    assert!(Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::ZERO, 40.0).is_err());
    assert!(Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 180.0).is_err());
    let sphere = uv_sphere(16, 32);
    assert!(contains(&sphere, Vec3::new(0.1, 0.2, 0.3)));
    assert!(!contains(&sphere, Vec3::new(0.1, 2.0, 0.3)));
    let probe = constant_probe([1.0; 3]);
    let e = build(&probe, &Method::Sh { order: 1, window: Window::None }).unwrap();
    let albedo = MipMap::new(&HdrImage::filled(4, 4, [0.5; 3]));
    let surface = Surface::Relit { albedo: &albedo, irradiance: e.as_ref() };
    let inside = Camera::look_at(Vec3::new(0.0, 0.0, 0.2), Vec3::ZERO, Vec3::Y, 40.0).unwrap();
    let err = render(&sphere, &inside, &surface, &probe, &black(8, 8, 1)).unwrap_err();
    assert!(err.to_string().contains("inside the mesh"), "{err}");
    let outside = Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 40.0).unwrap();
    assert!(render(&sphere, &outside, &surface, &probe, &black(0, 8, 1)).is_err());
    assert!(render(&sphere, &outside, &surface, &probe, &black(8, 8, 0)).is_err());
}

#[test]
fn framing_keeps_the_whole_mesh_in_view() {
    let mut mesh = uv_sphere(16, 32);
    for p in &mut mesh.positions {
        *p = *p * Vec3::new(3.0, 1.0, 1.0) + Vec3::new(10.0, -2.0, 4.0);
    }
    let (min, max) = (Vec3::new(7.0, -3.0, 3.0), Vec3::new(13.0, -1.0, 5.0));
    let camera = Camera::framing(min, max, 40.0, 1.5).unwrap();
    let probe = constant_probe([1.0; 3]);
    let e = build(&probe, &Method::Sh { order: 1, window: Window::None }).unwrap();
    let albedo = MipMap::new(&HdrImage::filled(4, 4, [0.5; 3]));
    let surface = Surface::Relit { albedo: &albedo, irradiance: e.as_ref() };
    let film = render(&mesh, &camera, &surface, &probe, &black(90, 60, 1)).unwrap();
    // Nothing touches the border, and the mesh fills a good part of the frame.
    let (w, h) = (90, 60);
    for x in 0..w {
        assert_eq!(film.coverage[x], 0.0);
        assert_eq!(film.coverage[(h - 1) * w + x], 0.0);
    }
    for y in 0..h {
        assert_eq!(film.coverage[y * w], 0.0);
        assert_eq!(film.coverage[y * w + w - 1], 0.0);
    }
    let covered = film.coverage.iter().filter(|c| **c > 0.0).count();
    assert!(covered > w * h / 12, "{covered}");
}

#[test]
fn an_obj_is_framed_along_its_widest_side() {
    // A sphere stretched 3x along one horizontal axis shows most area from the other one,
    // in profile; the closed form: an ellipsoid's projected area along an axis is π times the
    // product of the other two semi-axes, so 3π seen across the long axis against π along it.
    let check = |stretch: Vec3, up: Direction, expect: Direction| {
        let mut mesh = uv_sphere(16, 32);
        for p in &mut mesh.positions {
            *p *= stretch;
        }
        assert_eq!(relume_render::front_of(&mesh, up), expect, "stretched by {stretch}, {up:?} up");
        let (min, max) = (-stretch, stretch);
        let aim = relume_render::Aim { front: expect, up };
        let eye = Camera::framing_from(min, max, 40.0, 1.0, aim).unwrap().eye();
        // From the + side of that axis, 15° above the level.
        let level = (eye - up.vec() * eye.dot(up.vec())).normalize();
        assert!(level.dot(expect.vec()) > 0.999, "{eye}");
        assert!((eye.dot(up.vec()) / eye.length() - 15f32.to_radians().sin()).abs() < 1e-4, "{eye}");
    };
    check(Vec3::new(1.0, 1.0, 3.0), Direction::Y, Direction::X);
    check(Vec3::new(3.0, 1.0, 1.0), Direction::Y, Direction::Z);
    // A sphere shows the same area along both: +Z, as before.
    check(Vec3::ONE, Direction::Y, Direction::Z);
    // Z up, as a mesh from Blender without its axes converted: level is X and Y.
    check(Vec3::new(1.0, 3.0, 1.0), Direction::Z, Direction::X);
    check(Vec3::new(3.0, 1.0, 1.0), Direction::Z, Direction::Y);
    check(Vec3::new(1.0, 1.0, 3.0), Direction::Z, Direction::X);
}
