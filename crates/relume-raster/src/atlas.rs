//! Texture pages laid out in one texture: a scan exported with a texture per page becomes one
//! mesh and one texture, so that a pass that works in one texture (the mesh's shadows, the light
//! it throws on itself) sees every page at once.

use std::collections::HashMap;

use glam::Vec2;
use relume_probe::HdrImage;

use crate::{Error, ErrorKind, Mesh};

/// Pages side by side in rows, each inside a margin that repeats it as a wrapping texture does,
/// `gap` texels between margins. Each triangle is moved by whole tiles next to its page, so
/// that one crossing the page's border (u from −0.05 to 0.1) reaches into the margin, where the
/// page repeats, rather than into another page. A page's texel (x, y) is the atlas's texel
/// (x + left, y + top), centre on centre, so a raster of the atlas holds each page's raster
/// texel for texel, once [`Atlas::cut`] folds the margins back.
#[derive(Clone, Debug, PartialEq)]
pub struct Atlas {
    /// Every page's faces, in page order, UVs in the atlas.
    pub mesh: Mesh,
    /// The atlas's width in texels.
    pub width: usize,
    /// The atlas's height in texels.
    pub height: usize,
    /// Each page's place.
    pub places: Vec<Place>,
}

/// Where one page lies in an [`Atlas`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Place {
    /// The page's first column.
    pub left: usize,
    /// The page's first row.
    pub top: usize,
    /// The page's width in texels.
    pub width: usize,
    /// The page's height in texels.
    pub height: usize,
    /// Texels of the page repeated on each side of it.
    pub margin: usize,
}

/// The most texels an atlas may hold, as a texture's own limit: 2^28.
const MAX_TEXELS: usize = 1 << 28;

impl Atlas {
    /// Lays out `pages`, each its faces and its texture's size, in rows of about √n pages.
    /// Refused where a UV island is wider than its page: no margin repeats it once.
    pub fn new(pages: &[(&Mesh, (usize, usize))], gap: usize) -> Result<Atlas, Error> {
        let mut moved = Vec::with_capacity(pages.len());
        for (k, (mesh, size)) in pages.iter().enumerate() {
            if mesh.normals.len() != mesh.positions.len() {
                let detail = format!(
                    "page {k} has {} normals for {} vertices",
                    mesh.normals.len(),
                    mesh.positions.len()
                );
                return Err(Error::new("atlas", ErrorKind::Invalid, detail));
            }
            moved.push(into_tile(mesh, *size).ok_or_else(|| {
                let detail =
                    format!("page {k} has a UV island wider than its texture, which no margin repeats once");
                Error::new("atlas", ErrorKind::NotSupported, detail)
            })?);
        }
        let places = layout(pages.iter().zip(&moved).map(|((_, size), (_, margin))| (*size, *margin)), gap);
        let width = places.iter().map(|p| p.left + p.width + p.margin).max().unwrap_or(0);
        let height = places.iter().map(|p| p.top + p.height + p.margin).max().unwrap_or(0);
        if width.saturating_mul(height) > MAX_TEXELS || width == 0 || height == 0 {
            let detail = format!("{width}x{height} is empty or more than 2^28 texels");
            return Err(Error::new("atlas", ErrorKind::TooLarge, detail));
        }
        let size = Vec2::new(width as f32, height as f32);
        let mut mesh = Mesh::default();
        for ((page, _), place) in moved.iter().zip(&places) {
            let base = mesh.positions.len() as u32;
            let corner = Vec2::new(place.left as f32, place.top as f32);
            let scale = Vec2::new(place.width as f32, place.height as f32);
            mesh.positions.extend_from_slice(&page.positions);
            mesh.normals.extend_from_slice(&page.normals);
            mesh.uvs.extend(page.uvs.iter().map(|uv| (corner + *uv * scale) / size));
            mesh.triangles.extend(page.triangles.iter().map(|t| t.map(|k| k + base)));
        }
        mesh.normals_from_file = pages.iter().all(|(page, _)| page.normals_from_file);
        Ok(Atlas { mesh, width, height, places })
    }

    /// The pages' textures in their places, each repeated into its margin, the gaps black.
    pub fn assemble(&self, textures: &[&HdrImage]) -> Result<HdrImage, Error> {
        let pixels: Vec<&[[f32; 3]]> = textures.iter().map(|t| t.pixels()).collect();
        HdrImage::new(self.width, self.height, self.assemble_values(&pixels, [0.0; 3]))
    }

    /// The pages' per-texel values (row by row, each page its place's size) in their places and
    /// repeated into their margins, `empty` in the gaps: textures, masks.
    pub fn assemble_values<T: Copy>(&self, pages: &[&[T]], empty: T) -> Vec<T> {
        let mut atlas = vec![empty; self.width * self.height];
        for (values, place) in pages.iter().zip(&self.places) {
            let (w, h, m) = (place.width as i64, place.height as i64, place.margin as i64);
            if values.len() < (w * h) as usize {
                continue;
            }
            for y in -m..h + m {
                let row = (place.top as i64 + y) as usize * self.width;
                for x in -m..w + m {
                    let at = row + (place.left as i64 + x) as usize;
                    atlas[at] = values[(y.rem_euclid(h) * w + x.rem_euclid(w)) as usize];
                }
            }
        }
        atlas
    }

    /// Page `page`'s texels of an image the atlas's size, as [`Atlas::cut_values`] folds them.
    pub fn cut(&self, image: &HdrImage, covered: &[bool], page: usize) -> Result<HdrImage, Error> {
        let place = self.places[page];
        HdrImage::new(place.width, place.height, self.cut_values(image.pixels(), covered, page))
    }

    /// Page `page`'s values of a per-texel array the atlas's size, row by row: each texel's
    /// own where `covered` says a face covers it there, else the first of its repeats in the
    /// margin that a face covers (a triangle across the page's border drew it there), else its
    /// own.
    pub fn cut_values<T: Copy>(&self, values: &[T], covered: &[bool], page: usize) -> Vec<T> {
        let place = self.places[page];
        let (w, h, m) = (place.width as i64, place.height as i64, place.margin as i64);
        let index =
            |x: i64, y: i64| (place.top as i64 + y) as usize * self.width + (place.left as i64 + x) as usize;
        // The texel itself first, then its repeats a whole page away, as far as the margin.
        let (kx, ky) = (m / w + 1, m / h + 1);
        let repeats = |x: i64, y: i64| {
            let xs = (-kx..=kx).map(move |k| x + k * w).filter(move |&x| (-m..w + m).contains(&x));
            let ys = (-ky..=ky).map(move |k| y + k * h).filter(move |&y| (-m..h + m).contains(&y));
            let own = std::iter::once(index(x, y));
            own.chain(ys.flat_map(move |y| xs.clone().map(move |x| index(x, y))))
        };
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let own = index(x, y);
                let at = repeats(x, y).find(|&i| covered.get(i) == Some(&true)).unwrap_or(own);
                values[at]
            })
            .collect()
    }
}

/// `mesh` with each UV island (triangles joined by shared vertices) moved by whole tiles so
/// that its centroid lies in [0, 1)², and the margin in texels that the moved islands reach past
/// [0, 1] (with one to spare, as a texel's footprint does); `None` where an island is wider than
/// the texture. An island moves whole, so that the texels along its own seams stay as they are;
/// only those on the page's border are split between the page and its margin.
fn into_tile(mesh: &Mesh, (w, h): (usize, usize)) -> Option<(Mesh, usize)> {
    let islands = islands(mesh);
    let mut boxes: HashMap<usize, (Vec2, Vec2, Vec2, f32)> = HashMap::new();
    for (t, island) in mesh.triangles.iter().zip(&islands) {
        let uv = t.map(|k| mesh.uvs[k as usize]);
        let entry = boxes.entry(*island).or_insert((Vec2::MAX, Vec2::MIN, Vec2::ZERO, 0.0));
        for q in uv {
            (entry.0, entry.1) = (entry.0.min(q), entry.1.max(q));
        }
        (entry.2, entry.3) = (entry.2 + uv[0] + uv[1] + uv[2], entry.3 + 3.0);
    }
    let mut shifts: HashMap<usize, Vec2> = HashMap::new();
    let mut reach = 0.0f32;
    for (island, (lo, hi, sum, n)) in &boxes {
        let shift = -(*sum / *n).floor();
        if !(*hi - *lo).cmple(Vec2::ONE).all() {
            return None;
        }
        let past =
            (-(*lo + shift)).max(*hi + shift - Vec2::ONE).max(Vec2::ZERO) * Vec2::new(w as f32, h as f32);
        reach = reach.max(past.max_element());
        shifts.insert(*island, shift);
    }
    let mut out = mesh.clone();
    // Every vertex belongs to one island, so each moves once.
    let mut moved = vec![false; mesh.uvs.len()];
    for (t, island) in mesh.triangles.iter().zip(&islands) {
        for &k in t {
            if !std::mem::replace(&mut moved[k as usize], true) {
                out.uvs[k as usize] += shifts[island];
            }
        }
    }
    Some((out, reach.ceil() as usize + 1))
}

/// The island of each triangle: triangles that share a vertex share an island.
fn islands(mesh: &Mesh) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..mesh.positions.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in &mesh.triangles {
        let a = root(&mut parent, t[0] as usize);
        for &k in &t[1..] {
            let b = root(&mut parent, k as usize);
            parent[b] = a;
        }
    }
    mesh.triangles.iter().map(|t| root(&mut parent, t[0] as usize)).collect()
}

/// The width and height of an atlas of pages of `sizes`, `gap` texels apart, whose UV islands
/// stay within their pages (a margin of one texel): what a caller may budget before the meshes
/// are read. Islands that cross a page's border widen its margin by as far as they reach.
pub fn atlas_size(sizes: &[(usize, usize)], gap: usize) -> (usize, usize) {
    let places = layout(sizes.iter().map(|size| (*size, 1)), gap);
    let width = places.iter().map(|p| p.left + p.width + p.margin).max().unwrap_or(0);
    let height = places.iter().map(|p| p.top + p.height + p.margin).max().unwrap_or(0);
    (width, height)
}

/// Each page's first texel lies on a multiple of this many texels, so that a grid whose period
/// divides it (the visibility pass's coarse-to-fine levels, the gather points of a page up to
/// 8192 wide) falls on the page as it falls on the page alone.
pub const ALIGN: usize = 64;

/// Places for textures of `sizes` with their margins, in rows of ⌈√n⌉ pages, at least `gap`
/// texels between one margin and the next, each page's first texel on a multiple of [`ALIGN`].
fn layout(sizes: impl ExactSizeIterator<Item = ((usize, usize), usize)>, gap: usize) -> Vec<Place> {
    let per_row = (sizes.len() as f64).sqrt().ceil().max(1.0) as usize;
    let (mut places, mut x, mut row_top, mut row_bottom) = (Vec::new(), 0, 0, 0);
    for (k, ((width, height), margin)) in sizes.enumerate() {
        if k > 0 && k % per_row == 0 {
            (x, row_top) = (0, row_bottom + gap);
        }
        let (left, top) = ((x + margin).next_multiple_of(ALIGN), (row_top + margin).next_multiple_of(ALIGN));
        places.push(Place { left, top, width, height, margin });
        x = left + width + margin + gap;
        row_bottom = row_bottom.max(top + height + margin);
    }
    places
}
