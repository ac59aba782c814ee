//! Visibility against closed forms (a wedge, a quad with tilted normals, a box's shadow), a
//! fact of the shared bake, reuse against every texel's own rays, and thread counts (for the
//! shadows and for the light the mesh throws on itself).

use glam::{Vec2, Vec3};
use relume_probe::{HdrImage, Mapping, Probe, Rotation, luminance};
use relume_raster::{Mesh, RasterOptions, UvRaster, rasterize, uv_sphere};
use relume_visibility::{
    Bounces, Class, Lights, Mode, Occluders, Transport, Visibility, bounce, texel_visibility,
};

/// A mesh of quads, each `[corner, edge u, edge v]` with its UV rectangle `[u0, v0, u1, v1]`,
/// shading normals the face's unless `normal` says otherwise.
fn quads(quads: &[([Vec3; 3], [f32; 4])], normal: Option<Vec3>) -> Mesh {
    let mut m = Mesh::default();
    for (q, (corner, uv)) in quads.iter().enumerate() {
        let [o, a, b] = *corner;
        let face = a.cross(b).normalize();
        for (s, t) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            m.positions.push(o + a * s + b * t);
            m.normals.push(normal.unwrap_or(face));
            m.uvs.push(Vec2::new(uv[0] + (uv[2] - uv[0]) * s, uv[1] + (uv[3] - uv[1]) * t));
        }
        let k = 4 * q as u32;
        m.triangles.extend([[k, k + 1, k + 2], [k, k + 2, k + 3]]);
    }
    m
}

fn raster(mesh: &Mesh, w: usize, h: usize) -> UvRaster {
    rasterize(mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(w, h) }).unwrap()
}

/// E_vis / E(n) at texel `i`, by luminance.
fn visible(v: &Visibility, i: usize) -> f64 {
    let all = v.unblocked[i] as f64;
    if all == 0.0 {
        return 1.0;
    }
    1.0 - luminance(v.blocked[i]) as f64 / all
}

#[test]
fn a_wedge_of_dihedral_angle_phi_keeps_one_minus_cos_phi_over_two() {
    // Face A: y = 0 for x in [0, L]; face B hinged on the z axis at angle φ from A. Both are far
    // larger than the distance of A's texels from the edge, so B subtends the lune an infinite
    // face would: from the horizon toward the edge up to the direction of B, a great circle
    // tilted by π − φ, whose cosine-weighted share is (1 − cos(π − φ))/2.
    let lights = Lights::uniform_at(128).unwrap();
    for degrees in [45.0f32, 90.0, 135.0] {
        let phi = degrees.to_radians();
        // A is 100 deep; B and both faces' widths are 10^5, a thousand times the texels' distance.
        let (a, l) = (100.0, 1e5);
        let along = Vec3::new(phi.cos(), phi.sin(), 0.0);
        let mesh = quads(
            &[
                ([Vec3::new(0.0, 0.0, -l), Vec3::new(0.0, 0.0, 2.0 * l), Vec3::X * a], [0.0, 0.0, 0.5, 1.0]),
                ([Vec3::new(0.0, 0.0, -l), along * l, Vec3::new(0.0, 0.0, 2.0 * l)], [0.5, 0.0, 1.0, 1.0]),
            ],
            None,
        );
        let r = raster(&mesh, 1024, 8);
        let v = texel_visibility(&Occluders::new(&mesh).unwrap(), &mesh, &r, &lights, Mode::Every);
        let expect = (1.0 - phi.cos() as f64) / 2.0;
        // Texels at x from 5 to 60, mid-way along the edge.
        let mut checked = 0;
        for i in 0..r.texels() {
            let p = Vec3::from(r.position[i]);
            if !r.is_covered(i) || p.y.abs() > 1e-3 || !(5.0..60.0).contains(&p.x) || p.z.abs() > 0.5 * l {
                continue;
            }
            let got = visible(&v, i);
            // 8192 cells of about 2.8°: a boundary through them costs under 1%.
            assert!((got - expect).abs() < 0.01, "φ = {degrees}°, x = {}: {got} against {expect}", p.x);
            checked += 1;
        }
        assert!(checked > 10, "{checked}");
    }
}

#[test]
fn a_quad_with_shading_normals_tilted_by_delta_keeps_one_plus_cos_delta_over_two() {
    // Directions above the shading plane but below the face plane count as blocked, as rays
    // leaving the geometric surface would enter the mesh. Under a white sky the share that
    // stays is the lune between the two planes' hemispheres: (1 + cos δ)/2.
    let lights = Lights::uniform_at(128).unwrap();
    for degrees in [10.0f32, 30.0, 60.0] {
        let delta = degrees.to_radians();
        let n = Vec3::new(0.0, delta.cos(), delta.sin());
        let mesh = quads(&[([Vec3::ZERO, Vec3::Z, Vec3::X], [0.0, 0.0, 1.0, 1.0])], Some(n));
        let r = raster(&mesh, 8, 8);
        let v = texel_visibility(
            &Occluders::new(&mesh).unwrap(),
            &mesh,
            &r,
            &lights,
            Mode::Auto { tolerance: 0.01 },
        );
        assert_eq!(v.stats.rays, 0, "nothing stands above a lone quad");
        let expect = (1.0 + delta.cos() as f64) / 2.0;
        for i in (0..64).filter(|&i| r.is_covered(i)) {
            assert_eq!(v.class[i], Class::Open);
            let got = visible(&v, i);
            assert!((got - expect).abs() < 0.005, "δ = {degrees}°: {got} against {expect}");
        }
    }
}

/// A closed box `[lo, hi]`, its faces in small UV squares of the right half.
fn cube(lo: Vec3, hi: Vec3) -> Vec<([Vec3; 3], [f32; 4])> {
    let d = hi - lo;
    let (x, y, z) = (Vec3::X * d.x, Vec3::Y * d.y, Vec3::Z * d.z);
    // Each corner and two edges in the order whose cross product points out of the box.
    let faces = [(lo, x, z), (lo + y, z, x), (lo, y, x), (lo + z, x, y), (lo, z, y), (lo + x, y, z)];
    faces
        .iter()
        .enumerate()
        .map(|(k, (o, a, b))| {
            let u = 0.55 + 0.07 * k as f32;
            ([*o, *a, *b], [u, 0.1, u + 0.06, 0.16])
        })
        .collect()
}

/// Whether the ray from `p` toward `d` meets the box `[lo, hi]`: the slab test.
fn hits_box(p: Vec3, d: Vec3, (lo, hi): (Vec3, Vec3)) -> bool {
    let (t1, t2) = ((lo - p) / d, (hi - p) / d);
    let (near, far) = (t1.min(t2).max_element(), t1.max(t2).min_element());
    far >= near.max(0.0)
}

/// The lights of a lat-long sky `width` wide, of radiance `ambient`, with a disc of radiance
/// 500 where the direction's cosine to `sun` passes `cos`.
fn sun_sky(sun: Vec3, (width, cos): (usize, f32), ambient: f32) -> Lights {
    let g = relume_probe::Geometry::new(Mapping::LatLong, width, width / 2).unwrap();
    let sky = HdrImage::from_fn(width, width / 2, |x, y| {
        let d = g.pixel_direction(x, y).unwrap().vec();
        if d.dot(sun) > cos { [500.0; 3] } else { [ambient; 3] }
    });
    Lights::from_probe(&Probe::new(sky, Mapping::LatLong, Rotation::IDENTITY).unwrap()).unwrap()
}

#[test]
fn a_box_on_a_plane_under_one_source_takes_exactly_its_light_inside_the_shadow_and_nothing_outside() {
    // A black sky with one bright disc 40° up: the plane's texels in the box's shadow lose all
    // of its light, the others none of it; texels a shadow edge crosses are left out.
    let sun = Vec3::new(0.6, 40f32.to_radians().sin(), 0.3).normalize();
    let lights = sun_sky(sun, (512, 0.9995), 0.0);
    let (lo, hi) = (Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0));
    let half = 10.0;
    let mut faces = vec![(
        [Vec3::new(-half, 0.0, -half), Vec3::Z * 2.0 * half, Vec3::X * 2.0 * half],
        [0.0, 0.0, 0.5, 1.0],
    )];
    faces.extend(cube(lo, hi));
    let mesh = quads(&faces, None);
    let r = raster(&mesh, 512, 256);
    let v = texel_visibility(
        &Occluders::new(&mesh).unwrap(),
        &mesh,
        &r,
        &lights,
        Mode::Auto { tolerance: 0.005 },
    );
    let texel = 2.0 * half / 256.0;
    let (u, w) = sun.any_orthonormal_pair();
    let radius = 0.9995f32.acos();
    let mut disc = vec![sun];
    disc.extend((0..8).map(|k| {
        let a = k as f32 * std::f32::consts::FRAC_PI_4;
        (sun * radius.cos() + (u * a.cos() + w * a.sin()) * radius.sin()).normalize()
    }));
    let (mut inside, mut outside) = (0, 0);
    for i in 0..r.texels() {
        let p = Vec3::from(r.position[i]);
        if r.triangle(i).is_none_or(|t| t >= 2) || v.unblocked[i] == 0.0 {
            continue;
        }
        // Rays from the texel's four corners toward the disc's centre and eight points of its rim.
        let corners: Vec<bool> = [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
            .iter()
            .flat_map(|&(a, b)| {
                disc.iter().map(move |d| hits_box(p + Vec3::new(a, 0.0, b) * texel, *d, (lo, hi)))
            })
            .collect();
        let lost = luminance(v.blocked[i]) as f64 / v.unblocked[i] as f64;
        if corners.iter().all(|c| *c) {
            inside += 1;
            assert!((lost - 1.0).abs() < 1e-4, "in the shadow at {p}: lost {lost}");
        } else if corners.iter().all(|c| !*c) {
            outside += 1;
            assert_eq!(v.blocked[i], [0.0; 3], "outside the shadow at {p}");
        }
    }
    assert!(inside > 200 && outside > 10_000, "{inside} inside, {outside} outside");
}

#[test]
fn a_part_picked_out_of_the_mesh_is_shaded_by_the_rest_as_the_whole_mesh_shades_it() {
    // The box-on-a-plane scene under a sun, the plane alone picked as the part (as --object or
    // --material picks it): the box it leaves out still casts its shadow on the plane's
    // texels, exactly as in the whole mesh, and a gather ray that meets the box reads nothing.
    let sun = Vec3::new(0.6, 40f32.to_radians().sin(), 0.3).normalize();
    let lights = sun_sky(sun, (256, 0.999), 0.1);
    let plane = ([Vec3::new(-10.0, 0.0, -10.0), Vec3::Z * 20.0, Vec3::X * 20.0], [0.0, 0.0, 0.5, 1.0]);
    let mut faces = vec![plane];
    faces.extend(cube(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0)));
    let (whole, part) = (quads(&faces, None), quads(&[plane], None));
    let (r_whole, r_part) = (raster(&whole, 256, 128), raster(&part, 256, 128));
    let mode = Mode::Auto { tolerance: 0.005 };
    let around = Occluders::around(&part, &whole).unwrap();
    let alone = Occluders::new(&part).unwrap();
    let v_whole = texel_visibility(&Occluders::new(&whole).unwrap(), &whole, &r_whole, &lights, mode);
    let v_part = texel_visibility(&around, &part, &r_part, &lights, mode);
    let v_alone = texel_visibility(&alone, &part, &r_part, &lights, mode);
    let on_plane: Vec<usize> = (0..r_part.texels()).filter(|&i| r_part.triangle(i).is_some()).collect();
    assert!(on_plane.len() > 10_000, "{} texels", on_plane.len());
    let shaded = on_plane.iter().filter(|&&i| v_part.blocked[i] != [0.0; 3]).count();
    assert!(shaded > 100, "{shaded} texels shaded");
    assert!(on_plane.iter().all(|&i| v_part.blocked[i] == v_whole.blocked[i]), "the whole mesh's shadow");
    assert!(on_plane.iter().all(|&i| v_alone.blocked[i] == [0.0; 3]), "a plane alone shades nothing");
    assert!(around.textured(1) && !around.textured(2), "the part's two triangles, then the box's");
    // The plane's four edges; the box is closed.
    assert_eq!((around.len(), around.boundary_edges), (whole.triangles.len(), 4));
    let transport = Transport::new(&around, &part, &r_part, &v_part);
    assert!(transport.stats.outside_part_hits > 0 && transport.stats.lost_hits == 0, "{:?}", transport.stats);
    let light = transport.gather(&vec![[1.0; 3]; r_part.texels()]);
    assert!(light.iter().all(|l| *l == [0.0; 3]), "the box's light is not the plane's texture");
}

/// A box with flat faces: convex, every texel open.
#[test]
fn a_convex_mesh_with_flat_normals_is_all_open_with_zero_rays_and_nothing_blocked() {
    let mesh = quads(&cube(Vec3::ZERO, Vec3::ONE), None);
    let r = raster(&mesh, 256, 256);
    let probe = Probe::new(HdrImage::filled(64, 32, [1.0; 3]), Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let v = texel_visibility(
        &Occluders::new(&mesh).unwrap(),
        &mesh,
        &r,
        &Lights::from_probe(&probe).unwrap(),
        Mode::On,
    );
    assert_eq!((v.stats.traced, v.stats.horizon, v.stats.rays), (0, 0, 0));
    assert!(v.stats.open > 1000);
    assert!(v.blocked.iter().all(|b| *b == [0.0; 3]));
}

#[test]
fn a_non_finite_vertex_is_refused_and_degenerate_triangles_are_counted() {
    let mut mesh = uv_sphere(4, 8);
    mesh.positions[3].y = f32::NAN;
    let e = Occluders::new(&mesh).err().unwrap();
    assert_eq!(e.kind(), relume_probe::ErrorKind::Invalid);
    assert!(e.to_string().contains("vertex 3"), "{e}");
    let before = Occluders::new(&uv_sphere(4, 8)).unwrap().degenerate;
    let mut mesh = uv_sphere(4, 8);
    mesh.triangles.push([0, 0, 1]);
    assert_eq!(Occluders::new(&mesh).unwrap().degenerate, before + 1);
    // A lone quad is open: four edges bound it.
    assert_eq!(
        relume_visibility::boundary_edges(&quads(
            &[([Vec3::ZERO, Vec3::X, Vec3::Z], [0.0, 0.0, 1.0, 1.0])],
            None
        )),
        4
    );
    assert_eq!(relume_visibility::boundary_edges(&quads(&cube(Vec3::ZERO, Vec3::ONE), None)), 0);
}

fn spot() -> Option<(Mesh, Probe)> {
    let obj = relume_testkit::shared("meshes/spot/spot_triangulated.obj")?;
    let hdr = relume_testkit::shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr")?;
    let mesh = relume_raster::load(&obj, &relume_raster::LoadOptions::default()).unwrap();
    let image = relume_probe::io::read_image(&hdr, &Default::default()).unwrap().image;
    Some((mesh, Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap()))
}

#[test]
fn reusing_agreeing_neighbours_changes_the_irradiance_by_a_fifth_of_a_percent() {
    let Some((mesh, probe)) = spot() else { return };
    let r = rasterize(
        &mesh,
        &RasterOptions { gutter: 0, uv_range: relume_raster::UvRange::Wrap, ..RasterOptions::new(256, 256) },
    )
    .unwrap();
    let (occluders, lights) = (Occluders::new(&mesh).unwrap(), Lights::from_probe(&probe).unwrap());
    let reused = texel_visibility(&occluders, &mesh, &r, &lights, Mode::On);
    let every = texel_visibility(&occluders, &mesh, &r, &lights, Mode::Every);
    let mut changes: Vec<f64> = (0..r.texels())
        .filter(|&i| every.unblocked[i] > 0.0)
        .map(|i| (visible(&reused, i) - visible(&every, i)).abs())
        .collect();
    changes.sort_by(f64::total_cmp);
    let mean = changes.iter().sum::<f64>() / changes.len() as f64;
    let p99 = changes[changes.len() * 99 / 100];
    eprintln!(
        "reuse: {} rays against {}; E_vis/E changed by {mean:.5} mean, {p99:.4} p99",
        reused.stats.rays, every.stats.rays
    );
    // Measured at 256²: 0.13% mean, 1.2% p99, with half the rays; finer textures borrow more.
    // Against Mitsuba's shadowed bake it is not measurable: 1.01% mean albedo error either way.
    assert!(mean < 2e-3 && p99 < 0.015, "mean {mean}, p99 {p99}");
    assert!(reused.stats.rays * 10 < every.stats.rays * 7);
}

#[test]
fn visibility_is_bit_identical_at_one_and_two_threads() {
    let Some((mesh, probe)) = spot() else { return };
    let r = rasterize(
        &mesh,
        &RasterOptions { gutter: 0, uv_range: relume_raster::UvRange::Wrap, ..RasterOptions::new(128, 128) },
    )
    .unwrap();
    let lights = Lights::from_probe(&probe).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            texel_visibility(
                &Occluders::new(&mesh).unwrap(),
                &mesh,
                &r,
                &lights,
                Mode::Auto { tolerance: 0.005 },
            )
        })
    };
    let (one, two) = (run(1), run(2));
    assert!(one.stats.rays > 0);
    assert_eq!(one.class, two.class);
    let bits = |v: &[[f32; 3]]| v.iter().flat_map(|b| b.map(f32::to_bits)).collect::<Vec<_>>();
    assert_eq!(bits(&one.blocked), bits(&two.blocked));
    // The light Spot throws on itself, gathered and bounced, is the same at any thread count.
    let albedo = vec![[0.8f32, 0.6, 0.4]; r.texels()];
    let bounced = |threads: usize, v: &Visibility| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let transport = Transport::new(&Occluders::new(&mesh).unwrap(), &mesh, &r, v);
            let direct: Vec<[f32; 3]> = v.blocked.iter().map(|b| b.map(|x| 1.0 - x)).collect();
            (transport.stats.front_hits, bounce(&transport, &albedo, &direct, Bounces::Fixed(3)))
        })
    };
    let ((hits, one), (_, two)) = (bounced(1, &one), bounced(2, &two));
    assert!(hits > 0);
    assert_eq!(bits(&one.radiance), bits(&two.radiance));
}

#[test]
fn spots_shading_normals_stand_off_its_face_normals_by_a_few_degrees() {
    // The shared bake's per-texel shading and geometric normals (Mitsuba's): how far a smooth
    // normal leaves its face on a 5,856-triangle mesh, which sets the wedge below each face plane.
    let (Some(n), Some(g)) = (
        relume_testkit::shared("refs/bake/spot/texel_normal.exr"),
        relume_testkit::shared("refs/bake/spot/texel_geo_normal.exr"),
    ) else {
        return;
    };
    let read = |p: &std::path::Path| relume_probe::io::read_image(p, &Default::default()).unwrap().image;
    let (n, g) = (read(&n), read(&g));
    let mut angles: Vec<f64> = n
        .pixels()
        .iter()
        .zip(g.pixels())
        .filter(|(a, b)| Vec3::from(**a).length() > 0.5 && Vec3::from(**b).length() > 0.5)
        .map(|(a, b)| {
            (Vec3::from(*a).normalize().dot(Vec3::from(*b).normalize()).clamp(-1.0, 1.0) as f64)
                .acos()
                .to_degrees()
        })
        .collect();
    angles.sort_by(f64::total_cmp);
    let (mean, p95, max) = (
        angles.iter().sum::<f64>() / angles.len() as f64,
        angles[angles.len() * 95 / 100],
        angles[angles.len() - 1],
    );
    eprintln!(
        "Spot: shading against face normal {mean:.2}° mean, {p95:.2}° p95, {max:.1}° max over {} texels",
        angles.len()
    );
    // Measured: 4.7° mean, 12.8° p95, 56° max (docs/conventions.md, "Visibility").
    assert!((4.0..5.5).contains(&mean) && (11.0..15.0).contains(&p95), "{mean} {p95}");
}
