//! UV and camera rasterisation against closed forms, exact tilings and real meshes.

use glam::{Mat4, Vec2, Vec3};
use proptest::prelude::*;
use relume_probe::HdrImage;
#[cfg(feature = "gltf")]
use relume_raster::{AssetPart, encode_glb};
use relume_raster::{
    Atlas, ErrorKind, LoadOptions, MaterialUse, Mesh, NO_TRIANGLE, NormalSource, Positions, RasterOptions,
    UvRange, gltf_materials, load, rasterize, rasterize_camera, smooth_normals, uv_sphere,
};

fn quad(z: f32, uv0: Vec2, uv1: Vec2) -> Mesh {
    Mesh {
        positions: vec![
            Vec3::new(0.0, 0.0, z),
            Vec3::new(1.0, 0.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(0.0, 1.0, z),
        ],
        normals: vec![Vec3::Z; 4],
        uvs: vec![Vec2::new(uv0.x, uv1.y), Vec2::new(uv1.x, uv1.y), Vec2::new(uv1.x, uv0.y), uv0],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Mesh::default()
    }
}

#[test]
fn a_unit_quad_covers_every_texel_once_with_linear_positions() {
    let mesh = quad(0.0, Vec2::ZERO, Vec2::ONE);
    let r = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(37, 23) }).unwrap();
    assert_eq!(r.stats.texels_covered, 37 * 23);
    assert_eq!(r.stats.texels_overlapping, 0);
    for y in 0..23 {
        for x in 0..37 {
            let i = y * 37 + x;
            assert_eq!(r.coverage[i], 1.0);
            // u grows with x; v grows downward, and the quad's y = 1 − v.
            let (u, v) = ((x as f32 + 0.5) / 37.0, (y as f32 + 0.5) / 23.0);
            assert!(
                (Vec3::from(r.position[i]) - Vec3::new(u, 1.0 - v, 0.0)).length() < 1e-5,
                "{x},{y}: {:?}",
                r.position[i]
            );
            assert_eq!(r.normal[i], [0.0, 0.0, 1.0]);
        }
    }
}

/// The largest angle, over covered texels with |v − ½| ≤ `band`, between the rasterised normal
/// and the sphere's analytic normal at the texel's (u, v).
fn worst_normal_error(mesh: &Mesh, w: usize, h: usize, band: f32) -> f32 {
    let r = rasterize(mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(w, h) }).unwrap();
    let mut worst = 0.0f32;
    for i in 0..r.normal.len() {
        let (u, v) = (((i % w) as f32 + 0.5) / w as f32, ((i / w) as f32 + 0.5) / h as f32);
        if !r.is_covered(i) || (v - 0.5).abs() > band {
            continue;
        }
        let (theta, phi) = (std::f32::consts::PI * v, std::f32::consts::TAU * u);
        let analytic = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
        worst = worst.max(Vec3::from(r.normal[i]).angle_between(analytic));
    }
    worst
}

#[test]
fn a_uv_sphere_gets_its_analytic_normals() {
    let mut mesh = uv_sphere(128, 256);
    // The generator's own normals, interpolated: within 1e-3 of the analytic normal everywhere.
    mesh.normals = mesh.positions.clone();
    let file = worst_normal_error(&mesh, 256, 128, 0.5);
    // Computed angle-weighted normals, welded across the seam: within 1e-3 away from the pole
    // fans, whose skinny triangles bias the first ring's vertex normals (measured 5.7e-3 there).
    mesh.normals = relume_raster::smooth_normals(&mesh.positions, &mesh.triangles);
    let smooth = worst_normal_error(&mesh, 256, 128, 0.45);
    eprintln!("UV sphere normal error: file {file:.2e}, smooth {smooth:.2e}");
    assert!(file < 1e-3 && smooth < 1e-3, "file {file}, smooth {smooth}");
    // The poles are rows of zero-area triangles: counted, not drawn.
    let r = rasterize(&mesh, &RasterOptions::new(64, 32)).unwrap();
    assert_eq!(r.stats.degenerate_triangles, 2 * 256);
}

#[test]
fn mirrored_uvs_are_reported_as_overlaps_and_the_lowest_triangle_wins() {
    // Two quads mapped onto the same UV square, as with mirrored halves.
    let a = quad(0.0, Vec2::ZERO, Vec2::ONE);
    let mut b = quad(1.0, Vec2::ZERO, Vec2::ONE);
    for uv in &mut b.uvs {
        uv.x = 1.0 - uv.x;
    }
    let mut mesh = a.clone();
    let base = mesh.positions.len() as u32;
    mesh.positions.extend(b.positions);
    mesh.normals.extend(b.normals);
    mesh.uvs.extend(b.uvs);
    mesh.triangles.extend(b.triangles.iter().map(|t| t.map(|i| i + base)));
    let r = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(16, 16) }).unwrap();
    assert_eq!(r.stats.texels_overlapping, 256);
    assert!(
        (0..r.texels()).all(|i| r.triangle(i).is_some_and(|t| t < 2)),
        "the first quad's triangles own every texel"
    );
    assert!(r.position.iter().all(|p| p[2] == 0.0));
}

#[test]
fn skipping_positions_changes_nothing_else() {
    // A sphere's seam and poles give partial texels, and a gutter grown from them.
    let mesh = uv_sphere(12, 24);
    let keep = rasterize(&mesh, &RasterOptions { gutter: 3, ..RasterOptions::new(64, 32) }).unwrap();
    let skip = RasterOptions { gutter: 3, positions: Positions::Skip, ..RasterOptions::new(64, 32) };
    let skip = rasterize(&mesh, &skip).unwrap();
    assert!(skip.position.is_empty() && keep.position.len() == 64 * 32);
    assert!(keep.stats.texels_gutter > 0 && keep.stats.texels_partial > 0);
    assert_eq!(skip.stats, keep.stats);
    assert_eq!((&skip.coverage, &skip.normal), (&keep.coverage, &keep.normal));
    assert_eq!((&skip.overlap, &skip.gutter), (&keep.overlap, &keep.gutter));
    assert!((0..keep.texels()).all(|i| skip.triangle(i) == keep.triangle(i)));
}

#[test]
fn degenerate_triangles_are_counted_and_skipped() {
    let mut mesh = quad(0.0, Vec2::ZERO, Vec2::ONE);
    mesh.positions.push(Vec3::new(5.0, 5.0, 5.0));
    mesh.normals.push(Vec3::Z);
    mesh.uvs.push(Vec2::new(0.5, 0.5));
    // Zero UV area, and zero 3-D area.
    mesh.triangles.push([0, 4, 4]);
    mesh.triangles.push([0, 0, 1]);
    let r = rasterize(&mesh, &RasterOptions::new(8, 8)).unwrap();
    assert_eq!(r.stats.degenerate_triangles, 2);
    assert_eq!(r.stats.texels_covered, 64);
}

#[test]
fn uvs_outside_the_unit_square_wrap_by_default_clip_or_fail() {
    let mesh = quad(0.0, Vec2::new(0.5, 0.0), Vec2::new(1.5, 1.0));
    let reject = RasterOptions { uv_range: UvRange::Reject, ..RasterOptions::new(8, 8) };
    let err = rasterize(&mesh, &reject).unwrap_err();
    assert_eq!(err.kind(), relume_raster::ErrorKind::UvOutOfRange);
    assert!(err.to_string().contains("2 texture coordinates"), "{err}");
    let r = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(8, 8) }).unwrap();
    // Wrapped, the shifted quad still covers the whole texture exactly once, and both its
    // triangles cross the border.
    assert_eq!((r.stats.texels_covered, r.stats.texels_overlapping), (64, 0));
    assert_eq!(r.stats.triangles_crossing_border, 2);
    // Clipped, only its half inside [0, 1] remains.
    let r =
        rasterize(&mesh, &RasterOptions { gutter: 0, uv_range: UvRange::Clip, ..RasterOptions::new(8, 8) })
            .unwrap();
    assert_eq!(r.stats.texels_covered, 32);
}

#[test]
fn a_triangle_spanning_several_tiles_is_drawn_in_each() {
    // u from −1.5 to 2.5 wraps the texture four times over: every texel is covered, several
    // times over by the same triangle pair.
    let mesh = quad(0.0, Vec2::new(-1.5, 0.0), Vec2::new(2.5, 1.0));
    let r = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(16, 8) }).unwrap();
    assert_eq!(r.stats.texels_covered, 128);
    // Two tiles away, u from 2.25 to 2.75 lands on the middle half of the texture.
    let mesh = quad(0.0, Vec2::new(2.25, -3.0), Vec2::new(2.75, -2.0));
    let r = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(16, 8) }).unwrap();
    assert_eq!((r.stats.texels_covered, r.stats.texels_overlapping), (64, 0));
}

#[test]
fn gutters_grow_outward_by_the_asked_width() {
    let mesh = quad(0.0, Vec2::new(0.25, 0.25), Vec2::new(0.75, 0.75));
    let r = rasterize(&mesh, &RasterOptions { gutter: 2, ..RasterOptions::new(16, 16) }).unwrap();
    assert_eq!(r.stats.texels_covered, 64);
    // An 8×8 block grown by 2 on every side: 12×12.
    assert_eq!(r.stats.texels_gutter, 144 - 64);
    assert!(r.gutter[2 * 16 + 2] && !r.gutter[16 + 1]);
}

fn jittered_grid(n: usize, jitter: &[f32], diagonals: &[bool]) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let k = j * (n + 1) + i;
            let (mut u, mut v) = (i as f32 / n as f32, j as f32 / n as f32);
            // Interior vertices move by up to a fifth of a cell, so every cell stays convex and the
            // triangles tile the square; boundary vertices stay on its edges.
            if i > 0 && i < n {
                u += jitter[2 * k % jitter.len()] * 0.2 / n as f32;
            }
            if j > 0 && j < n {
                v += jitter[(2 * k + 1) % jitter.len()] * 0.2 / n as f32;
            }
            m.positions.push(Vec3::new(u, v, 0.0));
            m.uvs.push(Vec2::new(u, v));
            m.normals.push(Vec3::Z);
        }
    }
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) =
                (j * (n + 1) + i, j * (n + 1) + i + 1, (j + 1) * (n + 1) + i + 1, (j + 1) * (n + 1) + i);
            let [a, b, c, d] = [a, b, c, d].map(|v| v as u32);
            if diagonals[(j * n + i) % diagonals.len()] {
                m.triangles.push([a, b, c]);
                m.triangles.push([a, c, d]);
            } else {
                m.triangles.push([a, b, d]);
                // Wound the other way on purpose.
                m.triangles.push([b, d, c]);
            }
        }
    }
    m
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn random_triangulations_of_the_square_cover_every_texel_exactly_once(
        n in 1usize..12,
        w in 1usize..70,
        h in 1usize..70,
        jitter in proptest::collection::vec(-1.0f32..1.0, 64),
        diagonals in proptest::collection::vec(any::<bool>(), 16),
    ) {
        let mesh = jittered_grid(n, &jitter, &diagonals);
        let r = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(w, h) }).unwrap();
        prop_assert_eq!(r.stats.texels_covered, w * h, "cracks");
        prop_assert_eq!(r.stats.texels_overlapping, 0, "double coverage");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Each page of an atlas rasterises there as it does alone with its UVs wrapping, texel for
    /// texel, once the margins are folded back; nothing outside a page's margin is covered; and
    /// cutting an assembled atlas gives each texture back.
    #[test]
    fn an_atlas_holds_each_page_s_raster_texel_for_texel(
        sizes in proptest::collection::vec((3usize..40, 3usize..40), 1..6),
        corners in proptest::collection::vec((-0.4f32..0.9, -0.4f32..0.9, 0.2f32..0.6, 0.2f32..0.6), 6),
        gap in 0usize..4,
    ) {
        let meshes: Vec<Mesh> = corners
            .iter()
            .take(sizes.len())
            .enumerate()
            .map(|(k, (u, v, du, dv))| quad(k as f32, Vec2::new(*u, *v), Vec2::new(u + du, v + dv)))
            .collect();
        let pages: Vec<(&Mesh, (usize, usize))> = meshes.iter().zip(sizes.iter().copied()).collect();
        let atlas = Atlas::new(&pages, gap).unwrap();
        let whole = rasterize(&atlas.mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(atlas.width, atlas.height) }).unwrap();
        let covered: Vec<bool> = (0..atlas.width * atlas.height).map(|i| whole.is_covered(i)).collect();
        let mut near = vec![false; covered.len()];
        let (mut compared, mut differ) = (0, 0);
        for (((mesh, (w, h)), place), (_, _, du, dv)) in pages.iter().zip(&atlas.places).zip(&corners) {
            let alone = rasterize(mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(*w, *h) }).unwrap();
            // Vertices snap to 1/256 texel, and the moved UVs may round to the next step: a
            // point moves by up to that much of the world a texel spans (the quad is 1 wide).
            let tolerance = 2.0 / 256.0 / (du * *w as f32).min(dv * *h as f32) + 1e-5;
            for y in place.top - place.margin..place.top + place.height + place.margin {
                for x in place.left - place.margin..place.left + place.width + place.margin {
                    near[y * atlas.width + x] = true;
                }
            }
            let k = atlas.places.iter().position(|p| p == place).unwrap();
            let folded = atlas.cut_values(&covered, &covered, k);
            let positions = atlas.cut_values(&whole.position, &covered, k);
            // A texel on the page's border that an island crosses holds the island's two sides
            // alone, one in the atlas; and a partly covered texel's point is clamped onto the
            // triangle with the most samples there, which rounding may change. Either point may
            // move within the texel's footprint: two texels of the world.
            let texel = 2.0 / (du * *w as f32).min(dv * *h as f32);
            for i in 0..w * h {
                compared += 1;
                let loose = i % w == 0 || i % w == w - 1 || i / w == 0 || i / w == h - 1 || alone.coverage[i] < 1.0;
                // Rounding in the moved UVs may flip a texel whose centre lies on an edge.
                if alone.is_covered(i) != folded[i] {
                    differ += 1;
                } else if alone.is_covered(i) {
                    let (a, b) = (Vec3::from(alone.position[i]), Vec3::from(positions[i]));
                    let within = if loose { texel } else { tolerance };
                    prop_assert!(a.distance(b) < within, "texel {}: {:?} against {:?}", i, a, b);
                }
            }
        }
        prop_assert!(differ * 100 <= compared, "{} of {} texels differ", differ, compared);
        prop_assert!((0..covered.len()).all(|j| near[j] || !covered[j]), "a gap is covered");
        let textures: Vec<HdrImage> =
            sizes.iter().enumerate().map(|(k, (w, h))| HdrImage::from_fn(*w, *h, |x, y| [k as f32, x as f32, y as f32])).collect();
        let assembled = atlas.assemble(&textures.iter().collect::<Vec<_>>()).unwrap();
        for (k, texture) in textures.iter().enumerate() {
            prop_assert_eq!(&atlas.cut(&assembled, &covered, k).unwrap(), texture);
        }
    }
}

#[test]
fn an_atlas_refuses_a_uv_island_wider_than_its_page() {
    let (inside, wide) = (quad(0.0, Vec2::ZERO, Vec2::ONE), quad(0.0, Vec2::ZERO, Vec2::new(1.5, 1.0)));
    let e = Atlas::new(&[(&inside, (8, 8)), (&wide, (8, 8))], 2).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotSupported);
    assert!(e.to_string().contains("page 1 has a UV island wider than its texture"), "{e}");
}

#[test]
fn the_camera_keeps_the_nearer_of_two_quads() {
    let mut mesh = quad(0.0, Vec2::ZERO, Vec2::ONE);
    let far = quad(-1.0, Vec2::ZERO, Vec2::ONE);
    let base = mesh.positions.len() as u32;
    mesh.positions.extend(far.positions);
    mesh.normals.extend(far.normals);
    mesh.uvs.extend(far.uvs);
    // The far quad is drawn second and first: depth, not order, decides.
    let far_tris: Vec<[u32; 3]> = far.triangles.iter().map(|t| t.map(|i| i + base)).collect();
    for order in [0, 1] {
        let mut m = mesh.clone();
        if order == 0 {
            m.triangles.extend(&far_tris);
        } else {
            m.triangles = far_tris.iter().copied().chain(mesh.triangles.iter().copied()).collect();
        }
        let view = Mat4::look_at_rh(Vec3::new(0.5, 0.5, 3.0), Vec3::new(0.5, 0.5, 0.0), Vec3::Y);
        let proj = Mat4::perspective_rh(40f32.to_radians(), 1.0, 0.1, 100.0);
        let r = rasterize_camera(&m, proj * view, 64, 64, (0.5, 0.5)).unwrap();
        let centre = 32 * 64 + 32;
        let t = r.triangle[centre];
        assert!(
            m.positions[m.triangles[t as usize][0] as usize].z == 0.0,
            "order {order}: the near quad wins"
        );
    }
}

#[test]
fn camera_interpolation_is_perspective_correct() {
    // A plane y = 0 seen at a grazing angle: the interpolated position at each pixel must be the
    // ray-plane intersection through that pixel centre.
    let s = 20.0;
    let mesh = Mesh {
        positions: vec![
            Vec3::new(-s, 0.0, -s),
            Vec3::new(s, 0.0, -s),
            Vec3::new(s, 0.0, s),
            Vec3::new(-s, 0.0, s),
        ],
        normals: vec![Vec3::Y; 4],
        uvs: vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Mesh::default()
    };
    let eye = Vec3::new(0.0, 0.5, 4.0);
    let view = Mat4::look_at_rh(eye, Vec3::new(0.0, 0.0, -2.0), Vec3::Y);
    let proj = Mat4::perspective_rh(60f32.to_radians(), 1.0, 0.05, 100.0);
    let (w, h) = (96, 96);
    let r = rasterize_camera(&mesh, proj * view, w, h, (0.5, 0.5)).unwrap();
    let inverse = (proj * view).inverse();
    let mut checked = 0;
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if r.triangle[i] == NO_TRIANGLE {
                continue;
            }
            let t = mesh.triangles[r.triangle[i] as usize];
            let b = r.barycentrics[i];
            let p: Vec3 = (0..3).map(|k| b[k] * mesh.positions[t[k] as usize]).sum();
            let ndc = Vec3::new(
                (x as f32 + 0.5) / w as f32 * 2.0 - 1.0,
                1.0 - (y as f32 + 0.5) / h as f32 * 2.0,
                0.5,
            );
            let far = inverse.project_point3(ndc);
            let dir = (far - eye).normalize();
            let hit = eye + dir * (-eye.y / dir.y);
            assert!((p - hit).length() < 2e-3 * (hit - eye).length(), "({x},{y}): {p} vs {hit}");
            checked += 1;
        }
    }
    assert!(checked > w * h / 3, "{checked}");
}

#[test]
fn a_triangle_through_the_near_plane_is_clipped_not_dropped() {
    let mesh = Mesh {
        positions: vec![Vec3::new(-1.0, -0.2, 1.0), Vec3::new(1.0, -0.2, 1.0), Vec3::new(0.0, -0.2, -5.0)],
        normals: vec![Vec3::Y; 3],
        uvs: vec![Vec2::ZERO, Vec2::X, Vec2::Y],
        triangles: vec![[0, 1, 2]],
        ..Mesh::default()
    };
    let view = Mat4::look_at_rh(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y);
    let proj = Mat4::perspective_rh(90f32.to_radians(), 1.0, 0.1, 100.0);
    let r = rasterize_camera(&mesh, proj * view, 32, 32, (0.5, 0.5)).unwrap();
    let drawn = r.triangle.iter().filter(|t| **t != NO_TRIANGLE).count();
    assert!(drawn > 50, "{drawn}");
    assert!(r.depth.iter().all(|d| (0.0..=1.0).contains(d)));
}

#[test]
fn spot_rasterises_with_computed_smooth_normals() {
    let Some(path) = relume_testkit::shared("meshes/spot/spot_triangulated.obj") else { return };
    let mesh = load(&path, &LoadOptions::default()).unwrap();
    assert_eq!(mesh.triangles.len(), 5856);
    // Four of Spot's UVs lie just outside [0, 1]: refused only when asked, counted always.
    let reject = RasterOptions { uv_range: UvRange::Reject, ..RasterOptions::new(64, 64) };
    let err = rasterize(&mesh, &reject).map(|_| ()).unwrap_err().to_string();
    assert!(err.contains("4 texture coordinates"), "{err}");
    assert!(!mesh.normals_from_file, "the file has no normals");
    let distinct: std::collections::HashSet<[u32; 3]> =
        mesh.positions.iter().map(|p| p.to_array().map(f32::to_bits)).collect();
    assert_eq!(distinct.len(), 2930);
    assert!(mesh.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4));
    let r =
        rasterize(&mesh, &RasterOptions { uv_range: UvRange::Wrap, ..RasterOptions::new(512, 512) }).unwrap();
    let covered = r.stats.texels_covered as f64 / (512.0 * 512.0);
    // Spot's atlas fills a bit over half of its texture.
    assert!((0.3..0.8).contains(&covered), "coverage {covered}");
    assert_eq!(r.stats.degenerate_triangles, 0);
    assert_eq!(r.stats.uv_out_of_range, 4);
}

#[test]
fn spot_matches_the_independent_bake_mask() {
    // ../shared/data/refs/bake/spot/texel_mask.exr: Mitsuba's per-texel coverage at 512².
    let Some(mask) = relume_testkit::shared("refs/bake/spot/texel_mask.exr") else { return };
    let Some(obj) = relume_testkit::shared("refs/bake/spot/mesh_used.obj") else { return };
    let mesh = load(&obj, &LoadOptions { normals: NormalSource::File, ..LoadOptions::default() }).unwrap();
    let r = rasterize(
        &mesh,
        &RasterOptions { gutter: 0, uv_range: UvRange::Wrap, ..RasterOptions::new(512, 512) },
    )
    .unwrap();
    let theirs = read_exr_first_channel(&mask);
    let (mut agree, mut total) = (0usize, 0usize);
    for i in 0..512 * 512 {
        let ours = r.is_covered(i) && r.coverage[i] >= 0.5;
        let t = theirs[i] >= 0.5;
        agree += usize::from(ours == t);
        total += 1;
    }
    let fraction = agree as f64 / total as f64;
    eprintln!("Spot mask agreement with Mitsuba: {fraction:.5}");
    assert!(fraction > 0.995, "{fraction}");
}

fn read_exr_first_channel(path: &std::path::Path) -> Vec<f32> {
    use exr::prelude::*;
    let image = read_all_flat_layers_from_file(path).unwrap();
    let layer = &image.layer_data[0];
    layer.channel_data.list[0].sample_data.values_as_f32().collect()
}

#[test]
fn the_gltf_duck_loads_with_its_transforms() {
    let Some(path) = relume_testkit::shared("meshes/duck/Duck.glb") else { return };
    let mesh = load(&path, &LoadOptions::default()).unwrap();
    assert!(mesh.normals_from_file);
    assert!(mesh.triangles.len() > 1000);
    // The Khronos duck's node scales it by 0.01: raw positions reach ~100, world ones ~1.
    let extent = mesh.positions.iter().fold(0.0f32, |m, p| m.max(p.abs().max_element()));
    assert!(extent > 0.1 && extent < 10.0, "extent {extent}");
    let r = rasterize(&mesh, &RasterOptions::new(256, 256)).unwrap();
    assert!(r.stats.texels_covered > 1000);
    assert!(mesh.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-3));
}

#[test]
fn gltf_materials_lists_each_material_once_with_its_name_as_the_file_states_it() {
    let Some(path) = relume_testkit::shared("meshes/duck/Duck.glb") else { return };
    // The Khronos duck's one material, as its JSON names it.
    let listed = gltf_materials(&path, &LoadOptions::default()).unwrap();
    assert_eq!(listed, [MaterialUse { name: Some("blinn3-fx".into()), textured: true }]);
    assert_eq!(gltf_materials(std::path::Path::new("duck.obj"), &LoadOptions::default()).unwrap(), []);
}

#[cfg(feature = "gltf")]
#[test]
fn an_encoded_asset_names_each_part_s_material_even_with_json_s_special_characters() {
    let dir = std::env::temp_dir().join(format!("relume-raster-asset-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = (quad(0.0, Vec2::ZERO, Vec2::ONE), quad(1.0, Vec2::ZERO, Vec2::ONE));
    // Not a PNG, which neither the encoder nor the gltf crate decodes.
    let png = [0u8; 8];
    let names = ["skin", "a \"quoted\" \\ name\n"];
    let parts = [
        AssetPart { name: names[0], mesh: &a, png: &png },
        AssetPart { name: names[1], mesh: &b, png: &png },
    ];
    let mut bytes = Vec::new();
    encode_glb(&parts, "asset", &mut bytes).unwrap();
    let path = dir.join("asset.glb");
    std::fs::write(&path, &bytes).unwrap();
    // The gltf crate validates the JSON and reads the names back.
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap_or_else(|e| panic!("{e}"));
    let read: Vec<Option<&str>> = gltf.document.materials().map(|m| m.name()).collect();
    assert_eq!(read, names.map(Some));
    let listed: Vec<Option<String>> =
        gltf_materials(&path, &LoadOptions::default()).unwrap().into_iter().map(|m| m.name).collect();
    assert_eq!(listed, names.map(|n| Some(n.to_string())));
    // Each name picks its own part's faces.
    for (name, part) in names.iter().zip([&a, &b]) {
        let picked =
            load(&path, &LoadOptions { material: Some(name.to_string()), ..Default::default() }).unwrap();
        assert_eq!(picked.positions, part.positions, "{name}");
    }
}

#[test]
fn a_part_s_smooth_normals_are_the_whole_mesh_s_across_its_border() {
    // A unit cube without normals, each face its own material and UDIM tile: smoothing the whole
    // gives every corner the diagonal (±1, ±1, ±1)/√3, by symmetry of the three faces there.
    let dir = std::env::temp_dir().join(format!("relume-raster-part-normals-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut obj = String::new();
    for (x, y, z) in (0..8).map(|k| (k & 1, (k >> 1) & 1, (k >> 2) & 1)) {
        obj += &format!("v {x} {y} {z}\n");
    }
    // Face k's UVs fill the unit square of UDIM tile 1001 + k.
    for k in 0..6 {
        obj += &format!("vt {k} 0\nvt {} 0\nvt {} 1\nvt {k} 1\n", k + 1, k + 1);
    }
    // Each face counter-clockwise seen from outside, as corner indices (1-based).
    let faces = [[1, 3, 4, 2], [5, 6, 8, 7], [1, 2, 6, 5], [3, 7, 8, 4], [1, 5, 7, 3], [2, 4, 8, 6]];
    for (k, f) in faces.iter().enumerate() {
        let t = |c: usize| 4 * k + c + 1;
        obj += &format!(
            "usemtl face{k}\nf {}/{} {}/{} {}/{} {}/{}\n",
            f[0],
            t(0),
            f[1],
            t(1),
            f[2],
            t(2),
            f[3],
            t(3)
        );
    }
    let path = dir.join("cube.obj");
    std::fs::write(&path, obj).unwrap();
    let corner = |p: Vec3| (p * 2.0 - Vec3::ONE) / 3f32.sqrt();
    let whole = load(&path, &LoadOptions::default()).unwrap();
    for (p, n) in whole.positions.iter().zip(&whole.normals) {
        assert!(n.distance(corner(*p)) < 1e-5, "whole: {p} has {n}");
    }
    let tile = |k: u32| 1001 + k;
    let picks = (0..6).flat_map(|k| {
        [
            LoadOptions { material: Some(format!("face{k}")), ..Default::default() },
            LoadOptions { udim: Some(tile(k)), ..Default::default() },
        ]
    });
    for options in picks {
        let part = load(&path, &options).unwrap();
        assert_eq!(part.triangles.len(), 2, "{options:?}");
        for (p, n) in part.positions.iter().zip(&part.normals) {
            assert!(n.distance(corner(*p)) < 1e-5, "{options:?}: {p} has {n}");
        }
    }
}

#[test]
fn triangles_too_large_or_small_for_f32_squares_keep_their_normals() {
    // A quad 10^12 wide and one 10^-15 wide: an edge's squared length leaves f32 at both, and
    // the smooth normals still face +Z, and the quads are not taken as degenerate.
    for scale in [1e12f32, 1e-15] {
        let mut mesh = quad(0.0, Vec2::ZERO, Vec2::ONE);
        mesh.positions.iter_mut().for_each(|p| *p *= scale);
        assert_eq!(
            smooth_normals(&mesh.positions, &mesh.triangles),
            vec![Vec3::Z; mesh.positions.len()],
            "{scale}"
        );
        assert!(rasterize(&mesh, &RasterOptions::new(8, 8)).unwrap().stats.texels_covered > 0, "{scale}");
    }
}

#[test]
fn inconsistent_meshes_built_by_hand_are_errors() {
    let mut mesh = quad(0.0, Vec2::ZERO, Vec2::ONE);
    mesh.triangles.push([0, 1, 7]);
    assert!(rasterize(&mesh, &RasterOptions::new(8, 8)).unwrap_err().to_string().contains("indexes past"));
    let mut mesh = quad(0.0, Vec2::ZERO, Vec2::ONE);
    mesh.normals.pop();
    assert!(rasterize_camera(&mesh, Mat4::IDENTITY, 8, 8, (0.5, 0.5)).is_err());
    assert!(rasterize(&quad(0.0, Vec2::ZERO, Vec2::ONE), &RasterOptions::new(0, 8)).is_err());
    // Finite, but far enough that an edge's cross product overflows f32.
    let mut mesh = quad(0.0, Vec2::ZERO, Vec2::ONE);
    mesh.positions[1].x = 1e30;
    assert!(rasterize(&mesh, &RasterOptions::new(8, 8)).unwrap_err().to_string().contains("beyond ±1e18"));
}

#[test]
fn spot_matches_the_independent_bake_geometry() {
    // Mitsuba's per-texel shading normals and positions of the same mesh at 512².
    let Some(dir) = relume_testkit::shared("refs/bake/spot") else { return };
    let mesh = load(
        &dir.join("mesh_used.obj"),
        &LoadOptions { normals: NormalSource::File, ..LoadOptions::default() },
    )
    .unwrap();
    let r = rasterize(
        &mesh,
        &RasterOptions { gutter: 0, uv_range: UvRange::Wrap, ..RasterOptions::new(512, 512) },
    )
    .unwrap();
    let mask = read_exr_first_channel(&dir.join("texel_mask.exr"));
    let normals = read_exr_rgb(&dir.join("texel_normal.exr"));
    let positions = read_exr_rgb(&dir.join("texel_position.exr"));
    let (mut worst_angle, mut worst_offset, mut n) = (0.0f32, 0.0f32, 0);
    for i in 0..512 * 512 {
        // Interior texels: fully covered here and fully inside the mask there.
        if !r.is_covered(i) || r.coverage[i] < 1.0 || mask[i] < 0.999 {
            continue;
        }
        worst_angle = worst_angle.max(Vec3::from(r.normal[i]).angle_between(Vec3::from(normals[i])));
        worst_offset = worst_offset.max((Vec3::from(r.position[i]) - Vec3::from(positions[i])).length());
        n += 1;
    }
    eprintln!("Spot vs Mitsuba over {n} texels: normal {worst_angle:.2e} rad, position {worst_offset:.2e}");
    assert!(n > 100_000);
    // Measured 9.8e-4 rad and 1.5e-4: the positions are a few half-float steps apart, and both
    // are far below a texel (2e-3 of the model's size).
    assert!(worst_angle < 2e-3 && worst_offset < 5e-4, "normal {worst_angle}, position {worst_offset}");
}

fn read_exr_rgb(path: &std::path::Path) -> Vec<[f32; 3]> {
    let image = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| vec![[0.0f32; 3]; res.width() * res.height()],
        |v: &mut Vec<[f32; 3]>, p, (r, g, b, _): (f32, f32, f32, f32)| v[p.y() * 512 + p.x()] = [r, g, b],
    )
    .unwrap();
    image.layer_data.channel_data.pixels
}

/// Dilation as its definition says, a whole grid per pass: every empty texel beside a filled
/// one takes the mean of those (row-major order), all from the state before the pass. Returns
/// each pass's texels in index order.
fn dilate_by_definition(
    values: &mut [[f32; 3]],
    filled: &mut [bool],
    w: usize,
    h: usize,
    passes: usize,
) -> Vec<usize> {
    let mut grown = Vec::new();
    for _ in 0..passes {
        let mut pass = Vec::new();
        for i in (0..w * h).filter(|&i| !filled[i]) {
            let (x, y) = (i % w, i / w);
            let around: Vec<[f32; 3]> = (y.saturating_sub(1)..(y + 2).min(h))
                .flat_map(|ny| (x.saturating_sub(1)..(x + 2).min(w)).map(move |nx| ny * w + nx))
                .filter(|&j| j != i && filled[j])
                .map(|j| values[j])
                .collect();
            if !around.is_empty() {
                pass.push((i, relume_raster::dilate::mean_rgb(&around)));
            }
        }
        for &(i, v) in &pass {
            values[i] = v;
            filled[i] = true;
        }
        grown.extend(pass.iter().map(|(i, _)| *i));
    }
    grown
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// The frontier-following, banded dilation fills what a whole-grid pass does, bit for bit,
    /// on grids narrow and tall enough to span several bands of rows, and reports the same
    /// texels in the same order.
    #[test]
    fn dilation_matches_its_definition(
        w in 1usize..40,
        h in 1usize..90,
        seeds in proptest::collection::vec((0usize..3600, 0.0f32..4.0), 0..12),
        passes in 0usize..6,
    ) {
        let (mut values, mut filled) = (vec![[0.0f32; 3]; w * h], vec![false; w * h]);
        for (k, (at, v)) in seeds.iter().enumerate() {
            let i = at % (w * h);
            values[i] = [*v, k as f32, v * v];
            filled[i] = true;
        }
        let (mut expect_values, mut expect_filled) = (values.clone(), filled.clone());
        let expect = dilate_by_definition(&mut expect_values, &mut expect_filled, w, h, passes);
        let grown = relume_raster::dilate(&mut values, &mut filled, w, h, passes, relume_raster::dilate::mean_rgb);
        prop_assert_eq!(grown, expect);
        prop_assert_eq!(filled, expect_filled);
        let bits = |v: &[[f32; 3]]| v.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&values), bits(&expect_values));
    }
}

#[test]
fn dilation_grows_one_texel_per_pass_into_a_square() {
    let (w, h) = (9, 9);
    let mut values = vec![[0.0f32; 3]; w * h];
    let mut filled = vec![false; w * h];
    values[4 * w + 4] = [0.25, 0.5, 1.0];
    filled[4 * w + 4] = true;
    let grown = relume_raster::dilate(&mut values, &mut filled, w, h, 2, relume_raster::dilate::mean_rgb);
    // Chebyshev distance ≤ 2 from the centre: a 5 × 5 square, less the seed.
    assert_eq!(grown.len(), 24);
    for y in 0..h {
        for x in 0..w {
            let inside = x.abs_diff(4) <= 2 && y.abs_diff(4) <= 2;
            assert_eq!(filled[y * w + x], inside, "{x},{y}");
            if inside {
                assert_eq!(values[y * w + x], [0.25, 0.5, 1.0]);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]
    // Bounded fuzzing in CI: meshes of random, often degenerate or out-of-range, data through
    // both rasterisers. Errors are fine; panics are not.
    #[test]
    fn random_meshes_rasterise_or_fail_cleanly(
        positions in proptest::collection::vec((-1e3f32..1e3, -1e3f32..1e3, -1e3f32..1e3), 0..12),
        uvs in proptest::collection::vec((-2f32..2.0, -2f32..2.0), 0..12),
        triangles in proptest::collection::vec((0u32..14, 0u32..14, 0u32..14), 0..16),
        special in 0usize..4,
        wrap in any::<bool>(),
    ) {
        let n = positions.len().min(uvs.len());
        let mut mesh = Mesh {
            positions: positions[..n].iter().map(|p| Vec3::new(p.0, p.1, p.2)).collect(),
            normals: vec![Vec3::Z; n],
            uvs: uvs[..n].iter().map(|t| Vec2::new(t.0, t.1)).collect(),
            triangles: triangles.iter().map(|t| [t.0, t.1, t.2]).collect(),
            ..Mesh::default()
        };
        if n > 0 {
            mesh.positions[0] = [Vec3::ZERO, Vec3::splat(f32::NAN), Vec3::splat(f32::INFINITY), Vec3::splat(1e30)][special];
        }
        let range = if wrap { UvRange::Wrap } else { UvRange::Reject };
        if let Ok(r) = rasterize(&mesh, &RasterOptions { uv_range: range, ..RasterOptions::new(32, 32) }) {
            prop_assert!(r.normal.iter().flatten().all(|c| c.is_finite()));
            prop_assert!(r.position.iter().flatten().all(|c| c.is_finite()));
        }
        let clip = Mat4::perspective_rh(0.8, 1.0, 0.1, 100.0) * Mat4::look_at_rh(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y);
        if let Ok(r) = rasterize_camera(&mesh, clip, 16, 16, (0.5, 0.5)) {
            prop_assert!(r.barycentrics.iter().flatten().all(|c| c.is_finite()));
        }
    }
}

/// A glb container: the 12-byte header with the stated total length, then one chunk.
fn glb(stated_length: u32, chunk_type: &[u8; 4], chunk: &[u8]) -> Vec<u8> {
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&stated_length.to_le_bytes());
    out.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
    out.extend_from_slice(chunk_type);
    out.extend_from_slice(chunk);
    out
}

#[test]
fn a_glb_whose_header_states_less_than_itself_is_an_error() {
    // The first crash `cargo fuzz run mesh` found: a stated length below 12 bytes.
    let dir = std::env::temp_dir().join(format!("relume-raster-glb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for stated in [0u32, 3, 11] {
        let path = dir.join(format!("short_{stated}.glb"));
        std::fs::write(&path, glb(stated, b"JSON", b"{}  ")).unwrap();
        let message = load(&path, &LoadOptions::default()).unwrap_err().to_string();
        assert!(message.contains(&format!("short_{stated}.glb")), "{message}");
        assert!(message.contains("length"), "{message}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    // Bounded fuzzing in CI: random bytes behind plausible OBJ and glb beginnings, through the
    // loaders and the UV rasteriser, as `fuzz/fuzz_targets/mesh.rs` does without bounds.
    #[test]
    fn random_mesh_files_load_or_fail_cleanly(
        kind in 0usize..3,
        stated in 0u32..96,
        body in proptest::collection::vec(any::<u8>(), 0..80),
        lines in proptest::collection::vec((0usize..4, -3i32..6, -3i32..6, -3i32..6), 0..10),
    ) {
        let dir = std::env::temp_dir().join(format!("relume-raster-bytes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (name, bytes) = match kind {
            0 => ("random.glb", glb(stated, b"JSON", &body)),
            1 => ("random_bin.glb", glb(stated, b"BIN\0", &body)),
            _ => {
                let mut obj = String::new();
                for (tag, a, b, c) in &lines {
                    obj += &match tag {
                        0 => format!("v {a} {b} {c}\n"),
                        1 => format!("vt {} {}\n", *a as f32 / 4.0, *b as f32 / 4.0),
                        2 => format!("f {a}/{a} {b}/{b} {c}/{c}\n"),
                        _ => format!("f {a} {b} {c}\n"),
                    };
                }
                let mut bytes = obj.into_bytes();
                bytes.extend_from_slice(&body);
                ("random.obj", bytes)
            }
        };
        let path = dir.join(name);
        std::fs::write(&path, &bytes).unwrap();
        let options = LoadOptions { max_triangles: 1000, ..LoadOptions::default() };
        match load(&path, &options) {
            Ok(mesh) => {
                let _ = rasterize(&mesh, &RasterOptions { uv_range: UvRange::Wrap, ..RasterOptions::new(16, 16) });
            }
            Err(e) => prop_assert!(e.to_string().contains(name), "{e}"),
        }
    }
}

/// Triangles are counted without reading the mesh: Khronos's Duck has 4,212 (its published
/// count), Spot 5,856, and an OBJ's polygon of n corners n − 2, its comments and other lines
/// none.
#[test]
fn triangles_are_counted_as_the_files_hold_them() {
    let dir = std::env::temp_dir().join(format!("relume-raster-count-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let obj = dir.join("polygons.obj");
    let text = "# f 1 2 3\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0\nvt 0 0\n\
                f 1/1 2/1 3/1\nf 1/1 2/1 3/1 4/1 # a quad\n  f 1/1 2/1 3/1 5/1 4/1\nl 1 2\nfo 1 2 3\n";
    std::fs::write(&obj, text).unwrap();
    assert_eq!(relume_raster::triangle_count(&obj).unwrap(), 1 + 2 + 3);
    for (rel, count) in [("meshes/duck/Duck.glb", 4212), ("meshes/spot/spot_triangulated.obj", 5856)] {
        let Some(path) = relume_testkit::shared(rel) else { return };
        assert_eq!(relume_raster::triangle_count(&path).unwrap(), count, "{rel}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
