//! Geometry for relume: meshes from OBJ and glTF, rasterised in UV space so that every texel of
//! the object's texture knows its surface point and normal, and rasterised from a camera with a
//! depth buffer for the renderer; and a mesh with its texture written back out as binary glTF.
//!
//! **Key design decision:** one triangle setup for both rasterisers — vertices snapped to 1/256
//! pixel, exact integer edge functions and the top-left fill rule — so a texel on an edge that
//! two triangles share is written exactly once: no cracks and no double coverage, by
//! construction rather than by epsilon.
//!
//! `cargo run -p relume-raster --example uv_bake` rasterises a mesh (or a UV sphere) in texture space and prints its texel counts.
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use relume_raster::{Mesh, RasterOptions, rasterize};
//!
//! // A unit quad covering the whole texture.
//! let mesh = Mesh {
//!     positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
//!     normals: vec![Vec3::Z; 4],
//!     uvs: vec![Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0), Vec2::ZERO],
//!     triangles: vec![[0, 1, 2], [0, 2, 3]],
//!     ..Mesh::default()
//! };
//! let raster = rasterize(&mesh, &RasterOptions::new(8, 8))?;
//! assert_eq!(raster.stats.texels_covered, 64);
//! assert_eq!(raster.stats.texels_overlapping, 0);
//! # Ok::<(), relume_raster::Error>(())
//! ```

mod atlas;
mod camera;
pub mod dilate;
pub mod mesh;
mod setup;
mod uv;

pub use crate::atlas::{ALIGN, Atlas, Place, atlas_size};
pub use crate::camera::{CameraRaster, rasterize_camera};
pub use crate::dilate::dilate;
#[cfg(feature = "gltf")]
pub use crate::mesh::{AssetPart, encode_glb};
pub use crate::mesh::{
    BaseColor, LoadOptions, MaterialUse, Mesh, NormalSource, UdimLayout, base_color, gltf_materials, load,
    smooth_normals, triangle_count, udim_layout, uv_sphere,
};
pub use crate::uv::{NO_TRIANGLE, Positions, RasterOptions, RasterStats, UvRange, UvRaster, rasterize};

/// The error every relume library returns: what it is about, a kind to match on, the facts.
pub use relume_probe::{Error, ErrorKind};
