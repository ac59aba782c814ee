//! Whether a point lies inside a mesh, by the parity of ray crossings.

use glam::Vec3;
use relume_raster::Mesh;

/// Crossings of the ray `origin + t·dir`, t > 0, with the mesh's triangles (Möller–Trumbore).
fn crossings(mesh: &Mesh, origin: Vec3, dir: Vec3) -> usize {
    let mut count = 0;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|k| mesh.positions[k as usize]);
        let (e1, e2) = (b - a, c - a);
        let p = dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            continue;
        }
        let inv = 1.0 / det;
        let s = origin - a;
        let u = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(e1);
        let v = dir.dot(q) * inv;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        if e2.dot(q) * inv > 0.0 {
            count += 1;
        }
    }
    count
}

/// Whether `p` is inside the mesh: at least two of three rays in unrelated directions cross
/// it an odd number of times. Exact for closed meshes; for open ones, a majority vote.
pub fn contains(mesh: &Mesh, p: Vec3) -> bool {
    let dirs =
        [Vec3::new(0.5773, 0.5774, 0.5775), Vec3::new(-0.31, 0.82, -0.48), Vec3::new(0.13, -0.61, 0.78)];
    dirs.iter().filter(|d| crossings(mesh, p, d.normalize()) % 2 == 1).count() >= 2
}
