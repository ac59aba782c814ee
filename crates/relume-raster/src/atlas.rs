//! Texture pages laid out in one texture: a scan exported with a texture per page becomes one
//! mesh and one texture, so that a pass that works in one texture (the mesh's shadows, the light
//! it throws on itself) sees every page at once.

use glam::Vec2;
use relume_probe::HdrImage;

use crate::{Error, ErrorKind, Mesh};

/// Pages side by side in rows, `gap` texels apart, each page's faces with their UVs moved into
/// its place. A page's texel (x, y) is the atlas's texel (x + left, y + top), centre on centre,
/// so a raster of the atlas holds each page's raster texel for texel.
#[derive(Clone, Debug, PartialEq)]
pub struct Atlas {
    /// Every page's faces, in page order, UVs in the atlas.
    pub mesh: Mesh,
    /// The atlas's width in texels.
    pub width: usize,
    /// The atlas's height in texels.
    pub height: usize,
    /// Each page's place: its top-left texel and its size.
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
}

/// The most texels an atlas may hold, as a texture's own limit: 2^28.
const MAX_TEXELS: usize = 1 << 28;

impl Atlas {
    /// Lays out `pages`, each its faces and its texture's size, in rows of about √n pages.
    /// Refused where a page's UVs leave [0, 1]: wrapped, they would read a neighbour's texels.
    pub fn new(pages: &[(&Mesh, (usize, usize))], gap: usize) -> Result<Atlas, Error> {
        if let Some(k) = pages.iter().position(|(mesh, _)| !mesh.uvs.iter().all(|uv| in_unit(*uv))) {
            let detail = format!("page {k}'s UVs leave [0, 1], and an atlas holds a page once");
            return Err(Error::new("atlas", ErrorKind::NotSupported, detail));
        }
        if let Some(k) = pages.iter().position(|(mesh, _)| mesh.normals.len() != mesh.positions.len()) {
            let detail = format!(
                "page {k} has {} normals for {} vertices",
                pages[k].0.normals.len(),
                pages[k].0.positions.len()
            );
            return Err(Error::new("atlas", ErrorKind::Invalid, detail));
        }
        let places = layout(pages.iter().map(|(_, size)| *size), gap);
        let width = places.iter().map(|p| p.left + p.width).max().unwrap_or(0);
        let height = places.iter().map(|p| p.top + p.height).max().unwrap_or(0);
        if width.saturating_mul(height) > MAX_TEXELS || width == 0 || height == 0 {
            let detail = format!("{width}x{height} is empty or more than 2^28 texels");
            return Err(Error::new("atlas", ErrorKind::TooLarge, detail));
        }
        let size = Vec2::new(width as f32, height as f32);
        let mut mesh = Mesh::default();
        for ((page, _), place) in pages.iter().zip(&places) {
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

    /// The pages' textures in their places, the gaps black.
    pub fn assemble(&self, textures: &[&HdrImage]) -> HdrImage {
        let mut atlas = HdrImage::filled(self.width, self.height, [0.0; 3]);
        for (texture, place) in textures.iter().zip(&self.places) {
            let pixels = atlas.pixels_mut();
            for y in 0..place.height.min(texture.height()) {
                for x in 0..place.width.min(texture.width()) {
                    pixels[(place.top + y) * self.width + place.left + x] = texture.get(x, y);
                }
            }
        }
        atlas
    }

    /// Page `page`'s texels of an image the atlas's size.
    pub fn cut(&self, image: &HdrImage, page: usize) -> HdrImage {
        let place = self.places[page];
        HdrImage::from_fn(place.width, place.height, |x, y| image.get(place.left + x, place.top + y))
    }
}

/// Whether `uv` lies in the unit square, edges included.
fn in_unit(uv: Vec2) -> bool {
    (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)
}

/// Places for textures of `sizes`, in rows of ⌈√n⌉ pages, `gap` texels between pages and rows.
fn layout(sizes: impl ExactSizeIterator<Item = (usize, usize)>, gap: usize) -> Vec<Place> {
    let per_row = (sizes.len() as f64).sqrt().ceil().max(1.0) as usize;
    let (mut places, mut left, mut top, mut row_height) = (Vec::new(), 0, 0, 0);
    for (k, (width, height)) in sizes.enumerate() {
        if k > 0 && k % per_row == 0 {
            (left, top, row_height) = (0, top + row_height + gap, 0);
        }
        places.push(Place { left, top, width, height });
        left += width + gap;
        row_height = row_height.max(height);
    }
    places
}
