//! The mesh as occluders: its triangles in two BVHs from `obvhs`, a compressed wide one for
//! occlusion rays and a binary one whose boxes the classification walks.

use std::time::{Duration, Instant};

use glam::{Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use relume_raster::Mesh;

use crate::{Error, ErrorKind};

/// A mesh ready for occlusion queries.
pub struct Occluders {
    /// The non-degenerate triangles.
    triangles: Vec<Triangle>,
    /// The mesh triangle each of them is.
    faces: Vec<u32>,
    /// Each mesh triangle's unit geometric normal, by its winding; zero when degenerate.
    normals: Vec<Vec3>,
    rays: CwBvh,
    boxes: Bvh2,
    /// The least a ray's origin leaves the surface, along the geometric normal.
    offset: f32,
    /// Heights above a plane smaller than this are the plane itself (coplanar neighbours).
    flat: f32,
    /// Mesh triangles below this index are the part the texture holds; those from it on were
    /// left out of the part and only block light ([`Occluders::around`]).
    textured: usize,
    /// Triangles skipped as degenerate (zero area).
    pub degenerate: usize,
    /// Edges that one triangle alone uses, over every triangle ([`boundary_edges`]).
    pub boundary_edges: usize,
    /// Time spent building both BVHs.
    pub build_time: Duration,
}

/// Where a ray first meets the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// The mesh triangle.
    pub face: u32,
    /// The point on it.
    pub point: Vec3,
    /// Whether the ray meets the side its winding's normal faces.
    pub front: bool,
}

/// A ray leaves the surface by 1e-5 of its origin's largest coordinate (as Mitsuba offsets by
/// its position's magnitude), and at least by 1e-7 of the mesh's diagonal: a hundred times the
/// float rounding of a position, and far below any feature a texel resolves.
const OFFSET: f32 = 1e-5;
const MIN_OFFSET: f32 = 1e-7;

/// A vertex less than 1e-5 of the diagonal above a triangle's plane lies in it.
const FLAT: f32 = 1e-5;

/// The nodes a triangle's elevation bound opens before it takes the reach of the best node left
/// as its bound. On a bumpy surface a triangle's plane tilts through the whole mesh, and
/// opening every node it might reach made the bounds quadratic in the triangles.
const BOUND_NODES: usize = 512;

/// The nodes an elevation bound opens: once something above the plane is found, and while
/// nothing is.
#[derive(Clone, Copy)]
struct Budget {
    found: usize,
    open: usize,
}

/// The nodes opened while nothing found stands above the plane. A smooth convex mesh needs
/// about 2√n of its n triangles' nodes to prove a triangle open (605 at most on a UV sphere of
/// 65,024 triangles).
const OPEN_NODES: usize = 4096;

impl Occluders {
    /// Builds the occluders of `mesh`: refuses non-finite positions, skips degenerate triangles.
    pub fn new(mesh: &Mesh) -> Result<Occluders, Error> {
        Occluders::build(mesh, mesh.triangles.len())
    }

    /// Builds the occluders of `part` (a texture's faces, picked out of `whole`) and of the
    /// faces of `whole` that `part` lacks: the rest of the object still blocks its light. A
    /// face of `whole` is `part`'s where its corners lie at the same positions in the same
    /// order, as one loader reading one file gives them. `part`'s faces keep their indices.
    pub fn around(part: &Mesh, whole: &Mesh) -> Result<Occluders, Error> {
        let corners =
            |m: &Mesh, t: &[u32; 3]| t.map(|i| m.positions[i as usize].to_array().map(f32::to_bits));
        let own: std::collections::HashSet<[[u32; 3]; 3]> =
            part.triangles.iter().map(|t| corners(part, t)).collect();
        let base = part.positions.len() as u32;
        let mut scene =
            Mesh { positions: part.positions.clone(), triangles: part.triangles.clone(), ..Mesh::default() };
        scene.positions.extend_from_slice(&whole.positions);
        let rest = whole.triangles.iter().filter(|t| !own.contains(&corners(whole, t)));
        scene.triangles.extend(rest.map(|t| t.map(|i| i + base)));
        Occluders::build(&scene, part.triangles.len())
    }

    /// Whether mesh triangle `face` is of the part the texture holds: one left out of it
    /// blocks light, but the light it sends is not in the texture.
    pub fn textured(&self, face: u32) -> bool {
        (face as usize) < self.textured
    }

    fn build(mesh: &Mesh, textured: usize) -> Result<Occluders, Error> {
        if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::new(
                "the mesh",
                ErrorKind::Invalid,
                format!("vertex {i} is not finite: {:?}", mesh.positions[i]),
            ));
        }
        let boundary = boundary_edges(mesh);
        let start = Instant::now();
        let mut normals = Vec::with_capacity(mesh.triangles.len());
        let (mut triangles, mut faces) = (Vec::new(), Vec::new());
        for (face, t) in mesh.triangles.iter().enumerate() {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            normals.push(n);
            if n != Vec3::ZERO {
                triangles.push(Triangle { v0: a.into(), v1: b.into(), v2: c.into() });
                faces.push(face as u32);
            }
        }
        if triangles.is_empty() {
            return Err(Error::new("the mesh", ErrorKind::Invalid, "it has no triangle of non-zero area"));
        }
        let (lo, hi) = mesh
            .positions
            .iter()
            .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        let diagonal = (hi - lo).length().max(f32::MIN_POSITIVE);
        let mut unused = Duration::ZERO;
        let rays = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &triangles,
            BvhBuildParams::medium_build(),
            &mut unused,
        );
        let boxes =
            obvhs::bvh2::builder::build_bvh2_from_tris(&triangles, BvhBuildParams::fast_build(), &mut unused);
        Ok(Occluders {
            textured,
            degenerate: mesh.triangles.len() - triangles.len(),
            boundary_edges: boundary,
            triangles,
            faces,
            normals,
            rays,
            boxes,
            offset: MIN_OFFSET * diagonal,
            flat: FLAT * diagonal,
            build_time: start.elapsed(),
        })
    }

    /// Mesh triangle `face`'s unit geometric normal; zero when degenerate.
    pub fn normal(&self, face: u32) -> Vec3 {
        self.normals.get(face as usize).copied().unwrap_or(Vec3::ZERO)
    }

    /// Triangles in the BVH.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether the BVH is empty (never: [`Occluders::new`] refuses such a mesh).
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Whether a ray from `point` on a triangle with geometric normal `g` toward unit
    /// `direction` (above that triangle's plane) leaves the mesh.
    pub fn escapes(&self, point: Vec3, g: Vec3, direction: Vec3) -> bool {
        let offset = (OFFSET * point.abs().max_element()).max(self.offset);
        let origin = Vec3A::from(point + g * offset);
        let ray = Ray::new_inf(origin, direction.into());
        self.rays.ray_traverse_miss(ray, |ray, id| {
            self.triangles[self.rays.primitive_indices[id] as usize].intersect(ray)
        })
    }

    /// The first surface a ray from `point` on a triangle with geometric normal `g` toward
    /// unit `direction` (above that triangle's plane) meets, if any.
    pub fn closest(&self, point: Vec3, g: Vec3, direction: Vec3) -> Option<Hit> {
        let offset = (OFFSET * point.abs().max_element()).max(self.offset);
        let origin = point + g * offset;
        let ray = Ray::new_inf(origin.into(), direction.into());
        let mut hit = RayHit::none();
        let found = self.rays.ray_traverse(ray, &mut hit, |ray, id| {
            self.triangles[self.rays.primitive_indices[id] as usize].intersect(ray)
        });
        if !found {
            return None;
        }
        let face = self.faces[self.rays.primitive_indices[hit.primitive_id as usize] as usize];
        Some(Hit { face, point: origin + direction * hit.t, front: self.normal(face).dot(direction) < 0.0 })
    }

    /// An upper bound on the sine of the elevation, above mesh triangle `face`'s plane, of any
    /// geometry seen from any point of it: 0 when nothing stands above the plane (the triangle
    /// is open), 1 when something touches it from above. For each triangle above the plane it
    /// takes the height of its highest vertex over the gap between the two triangles' boxes;
    /// after 512 nodes of the tree (4096 while nothing is found above the plane), the highest
    /// any node left could reach.
    pub fn elevation_bound(&self, face: u32, corners: [Vec3; 3]) -> f32 {
        self.elevation_bound_within(face, corners, Budget { found: BOUND_NODES, open: OPEN_NODES })
    }

    /// [`Occluders::elevation_bound`], opening at most `budget`'s nodes.
    fn elevation_bound_within(&self, face: u32, corners: [Vec3; 3], budget: Budget) -> f32 {
        let g = self.normal(face);
        if g == Vec3::ZERO {
            return 0.0;
        }
        let (p0, flat) = (corners[0], self.flat);
        let (lo, hi) =
            (corners[0].min(corners[1]).min(corners[2]), corners[0].max(corners[1]).max(corners[2]));
        let height = |v: Vec3A| g.dot(Vec3::from(v) - p0);
        let box_height = |min: Vec3A, max: Vec3A| {
            // The corner furthest along g.
            let far = Vec3::select(g.cmpge(Vec3::ZERO), max.into(), min.into());
            g.dot(far - p0)
        };
        let nodes = &self.boxes.nodes;
        // What any triangle inside a node can reach: its box's height over the gap to it. A
        // node that cannot raise the bound found so far is not opened, and the more promising
        // of two children is opened first.
        let reach = |k: usize| {
            let node = &nodes[k];
            let top = box_height(node.aabb.min, node.aabb.max);
            if top <= flat {
                return 0.0;
            }
            let gap = box_gap((lo, hi), (node.aabb.min.into(), node.aabb.max.into()));
            if gap > 0.0 { (top / gap).min(1.0) } else { 1.0 }
        };
        let mut bound = 0.0f32;
        let mut stack = vec![(0usize, reach(0))];
        let mut opened = 0;
        while let Some((k, can)) = stack.pop() {
            if can <= bound {
                continue;
            }
            // Out of nodes to open: this node and those left reach no higher than the highest.
            // While nothing is found above the plane, the search goes on longer: proving the
            // triangle open spares its texels every ray.
            if opened >= if bound > 0.0 { budget.found } else { budget.open } {
                return stack.iter().fold(can, |top, (_, r)| top.max(*r));
            }
            opened += 1;
            let node = &nodes[k];
            if !node.is_leaf() {
                let (a, b) = (node.first_index as usize, node.first_index as usize + 1);
                let (ra, rb) = (reach(a), reach(b));
                stack.extend(if ra < rb { [(a, ra), (b, rb)] } else { [(b, rb), (a, ra)] });
                continue;
            }
            for slot in node.first_index..node.first_index + node.prim_count {
                let t = &self.triangles[self.boxes.primitive_indices[slot as usize] as usize];
                let top = height(t.v0).max(height(t.v1)).max(height(t.v2));
                if top <= flat {
                    continue;
                }
                let gap =
                    box_gap((lo, hi), (t.v0.min(t.v1).min(t.v2).into(), t.v0.max(t.v1).max(t.v2).into()));
                bound = bound.max(if gap > 0.0 { (top / gap).min(1.0) } else { 1.0 });
                if bound >= 1.0 {
                    return 1.0;
                }
            }
        }
        bound
    }
}

/// Edges that only one triangle uses, with vertices welded by position (UV seams split
/// vertices, not the surface): the holes of a mesh that is not closed. Degenerate triangles
/// count like any other.
pub fn boundary_edges(mesh: &Mesh) -> usize {
    let mut ids = std::collections::HashMap::new();
    let welded: Vec<u32> = mesh
        .positions
        .iter()
        .map(|p| {
            let next = ids.len() as u32;
            *ids.entry(p.to_array().map(f32::to_bits)).or_insert(next)
        })
        .collect();
    let mut uses: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
    for t in &mesh.triangles {
        let v = t.map(|i| welded[i as usize]);
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            if a != b {
                *uses.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
    }
    uses.values().filter(|n| **n == 1).count()
}

/// The distance between two boxes; 0 when they touch or overlap.
fn box_gap((a_lo, a_hi): (Vec3, Vec3), (b_lo, b_hi): (Vec3, Vec3)) -> f32 {
    let d = (b_lo - a_hi).max(a_lo - b_hi).max(Vec3::ZERO);
    d.length()
}

#[cfg(test)]
mod tests {
    use super::{Occluders, box_gap};
    use glam::{Vec2, Vec3};
    use relume_raster::Mesh;

    /// The elevation bound by its definition: every triangle standing above the plane, no tree.
    fn elevation_bound_of_every_triangle(o: &Occluders, face: u32, corners: [Vec3; 3]) -> f32 {
        let g = o.normal(face);
        if g == Vec3::ZERO {
            return 0.0;
        }
        let (lo, hi) =
            (corners[0].min(corners[1]).min(corners[2]), corners[0].max(corners[1]).max(corners[2]));
        let height = |v: Vec3| g.dot(v - corners[0]);
        let mut bound = 0.0f32;
        for t in &o.triangles {
            let [a, b, c] = [t.v0, t.v1, t.v2].map(Vec3::from);
            let top = height(a).max(height(b)).max(height(c));
            if top > o.flat {
                let gap = box_gap((lo, hi), (a.min(b).min(c), a.max(b).max(c)));
                bound = bound.max(if gap > 0.0 { (top / gap).min(1.0) } else { 1.0 });
            }
        }
        bound
    }

    /// The tree's pruned search finds the same bound, bit for bit, as every triangle's, on every
    /// face of a crumpled sphere and of a convex one.
    #[test]
    fn elevation_bounds_are_the_maxima_over_every_triangle() {
        let mut crumpled = relume_raster::uv_sphere(31, 32);
        for p in &mut crumpled.positions {
            let (theta, phi) = (p.y.clamp(-1.0, 1.0).acos(), p.z.atan2(p.x));
            *p *= 1.0 + 0.2 * (9.0 * theta).sin() * (7.0 * phi).cos();
        }
        // Bounds strictly between 0 and 1 the crumpled sphere must have, and the convex one
        // may not: something above the plane, but not touching it.
        for (mesh, least, most) in [(crumpled, 20, usize::MAX), (relume_raster::uv_sphere(12, 16), 0, 0)] {
            let o = Occluders::new(&mesh).unwrap();
            let mut between = 0;
            for (f, t) in mesh.triangles.iter().enumerate() {
                let corners = t.map(|i| mesh.positions[i as usize]);
                let (got, expect) = (
                    o.elevation_bound(f as u32, corners),
                    elevation_bound_of_every_triangle(&o, f as u32, corners),
                );
                assert_eq!(got.to_bits(), expect.to_bits(), "face {f}: {got} against {expect}");
                between += usize::from(got > 0.0 && got < 1.0);
            }
            assert!((least..=most).contains(&between), "{between} bounds in (0, 1)");
        }
    }

    /// A bumpy grid, `n` × `n` quads over the unit square, its heights a ramp of period 5:
    /// each triangle's plane tilts through the whole grid.
    fn bumpy_grid(n: u32) -> Mesh {
        let vertex = |k: u32| (k % (n + 1), k / (n + 1));
        let positions = (0..(n + 1) * (n + 1))
            .map(vertex)
            .map(|(i, j)| Vec3::new(i as f32, ((7 * i + 3 * j) % 5) as f32 * 0.2, j as f32) / n as f32)
            .collect::<Vec<_>>();
        let triangles = (0..n * n)
            .flat_map(|q| {
                let (i, j) = (q % n, q / n);
                let [a, b, c, d] =
                    [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)].map(|(i, j)| j * (n + 1) + i);
                [[a, c, b], [a, d, c]]
            })
            .collect();
        let count = positions.len();
        Mesh {
            positions,
            normals: vec![Vec3::Y; count],
            uvs: vec![Vec2::ZERO; count],
            triangles,
            ..Mesh::default()
        }
    }

    /// Where the search runs out of nodes to open, its bound is still never under any
    /// triangle's, and never over 1. The budgets are small enough that many searches run out.
    #[test]
    fn elevation_bounds_cut_short_stay_above_every_triangle_s() {
        let mesh = bumpy_grid(40);
        let o = Occluders::new(&mesh).unwrap();
        let mut loose = 0;
        for (f, t) in mesh.triangles.iter().enumerate() {
            let corners = t.map(|i| mesh.positions[i as usize]);
            let (got, exact) = (
                o.elevation_bound_within(f as u32, corners, super::Budget { found: 16, open: 64 }),
                elevation_bound_of_every_triangle(&o, f as u32, corners),
            );
            assert!(got >= exact && got <= 1.0, "face {f}: {got} against {exact}");
            loose += usize::from(got > exact);
        }
        assert!(loose > 0, "no search ran out of nodes");
    }

    /// A convex sphere's triangles are proven open however small the budget for a bound once
    /// something is found: nothing ever is, and proving it opens up to 136 nodes here.
    #[test]
    fn a_convex_mesh_is_proven_open_on_the_longer_budget() {
        let mesh = relume_raster::uv_sphere(32, 64);
        let o = Occluders::new(&mesh).unwrap();
        for (f, t) in mesh.triangles.iter().enumerate() {
            let corners = t.map(|i| mesh.positions[i as usize]);
            let got = o.elevation_bound_within(f as u32, corners, super::Budget { found: 16, open: 4096 });
            assert_eq!(got, 0.0, "face {f}");
        }
    }

    #[test]
    fn box_gaps_are_euclidean_and_zero_when_touching() {
        let unit = (Vec3::ZERO, Vec3::ONE);
        assert_eq!(box_gap(unit, (Vec3::new(4.0, 5.0, 0.5), Vec3::new(5.0, 6.0, 0.7))), 5.0);
        assert_eq!(box_gap(unit, (Vec3::ONE, Vec3::splat(2.0))), 0.0);
        assert_eq!(box_gap(unit, (Vec3::splat(0.2), Vec3::splat(0.4))), 0.0);
    }
}
