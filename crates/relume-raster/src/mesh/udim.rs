//! UDIM tiles: a layout that spreads a mesh's UV islands over unit squares of the UV plane,
//! one texture each, numbered 1001 + ⌊u⌋ + 10·⌊v⌋ with v upward (Mari, Maya, Blender).

use std::collections::HashMap;

use glam::Vec2;

use super::Mesh;
use crate::Error;

/// The first UDIM tile, (0, 0) to (1, 1).
pub const FIRST_TILE: u32 = 1001;
/// The last: ten tiles across, a hundred up.
pub const LAST_TILE: u32 = 1999;

/// The tile that `uv` lies in; relume's v runs down from the top of tile 1001, so its row is
/// ⌊1 − v⌋. `None` outside every tile.
fn tile_at(uv: Vec2) -> Option<u32> {
    let (col, row) = (uv.x.floor(), (1.0 - uv.y).floor());
    let inside = (0.0..10.0).contains(&col) && (0.0..100.0).contains(&row);
    inside.then(|| FIRST_TILE + col as u32 + 10 * row as u32)
}

/// The column and row of tile `tile`: u − col and v + row bring it to [0, 1]².
fn col_row(tile: u32) -> (f32, f32) {
    let k = tile - FIRST_TILE;
    ((k % 10) as f32, (k / 10) as f32)
}

/// The tile of triangle `t`, by its centroid; `None` outside every tile.
fn triangle_tile(mesh: &Mesh, t: &[u32; 3]) -> Option<u32> {
    tile_at(t.iter().map(|&i| mesh.uvs[i as usize]).sum::<Vec2>() / 3.0)
}

/// How a mesh's triangles lie on the UDIM tiles.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct UdimLayout {
    /// The tiles that hold a triangle's centroid, in order, each with how many.
    pub tiles: Vec<(u32, usize)>,
    /// Triangles whose corners lie in more than one tile: a UDIM layout has next to none,
    /// since each island sits in one tile, where a texture repeated across a face has many.
    pub crossing: usize,
}

/// The tiles `mesh`'s triangles lie in.
pub fn udim_layout(mesh: &Mesh) -> UdimLayout {
    let mut tiles: Vec<(u32, usize)> = Vec::new();
    let mut crossing = 0;
    for t in &mesh.triangles {
        if let Some(tile) = triangle_tile(mesh, t) {
            match tiles.iter_mut().find(|(k, _)| *k == tile) {
                Some((_, n)) => *n += 1,
                None => tiles.push((tile, 1)),
            }
        }
        // A corner on a tile's edge belongs to the next tile as much as to this one: compare
        // the tiles of the corners pulled a hair toward the centroid.
        let centre = t.iter().map(|&i| mesh.uvs[i as usize]).sum::<Vec2>() / 3.0;
        let pulled = t.map(|i| tile_at(mesh.uvs[i as usize].lerp(centre, 1e-4)));
        crossing += usize::from(pulled.iter().any(|c| *c != pulled[0]));
    }
    tiles.sort_unstable();
    UdimLayout { tiles, crossing }
}

/// Keeps the triangles of UDIM tile `tile`, by their centroids, with their vertices and the UVs
/// moved into [0, 1]²; refuses a tile that holds none, naming those that do.
pub(super) fn keep_tile(mesh: &mut Mesh, tile: u32, what: &str) -> Result<(), Error> {
    let (col, row) = col_row(tile);
    let kept: Vec<[u32; 3]> =
        mesh.triangles.iter().filter(|t| triangle_tile(mesh, t) == Some(tile)).copied().collect();
    if kept.is_empty() {
        let tiles: Vec<String> = udim_layout(mesh).tiles.iter().map(|(t, _)| t.to_string()).collect();
        let found = if tiles.is_empty() { "none".to_string() } else { tiles.join(", ") };
        return Err(Error::invalid(
            what,
            format!("no faces in UDIM tile {tile} (its faces lie in tiles {found})"),
        ));
    }
    let mut index: HashMap<u32, u32> = HashMap::new();
    let mut picked = Mesh { normals_from_file: mesh.normals_from_file, ..Mesh::default() };
    let normals = mesh.normals.len() == mesh.positions.len();
    for t in &kept {
        let corners = t.map(|i| {
            *index.entry(i).or_insert_with(|| {
                let k = i as usize;
                picked.positions.push(mesh.positions[k]);
                picked.uvs.push(mesh.uvs[k] - Vec2::new(col, -row));
                if normals {
                    picked.normals.push(mesh.normals[k]);
                }
                (picked.positions.len() - 1) as u32
            })
        });
        picked.triangles.push(corners);
    }
    picked.warnings = std::mem::take(&mut mesh.warnings);
    picked.texture_pages = std::mem::take(&mut mesh.texture_pages);
    *mesh = picked;
    Ok(())
}
