//! Where a mesh shades itself and lights itself: for every texel of a UV raster, the light its
//! own mesh blocks, and the light the mesh's own surface sends it.
//!
//! The paper assumes an object casts no shadow on itself. With visibility V(x, ω),
//! E_vis(x) = Σ_ω L(ω) V(x, ω) max(0, n·ω) dΩ, written here as E_vis = E(n) − E_blocked(x):
//! any evaluator of `relume-prefilter` stays the source of E(n), and this crate says only what
//! to take away ([`Visibility::blocked`]). `relume-albedo` and `relume-render` take that as
//! plain per-texel data, so neither depends on this crate.
//!
//! **Key design decision:** rays are spent only where they can change the answer. Each
//! triangle first gets a rigorous bound on how high any geometry stands above its plane (its
//! BVH, from `obvhs`, walked with boxes); a triangle with nothing above it is open and needs no
//! ray, and a texel whose occluders are so low that they could block less than the tolerance is
//! treated as open with the bound recorded. Only the rest are traced, and only toward directions
//! below that bound. Rays leave from the geometric surface, offset along the face normal, and
//! a direction above the shading plane but below the face plane counts as blocked, as in
//! Mitsuba. Compact sources (the hybrid method's) get shadow rays over their extent, so a
//! sun's shadow keeps its edge; the rest of the probe is tested in coarse cells whose radiance
//! moments are exact.
//!
//! The light the mesh throws on itself ([`Transport`]) is fixed once, by closest-hit rays from
//! gather points, as a sparse linear map from a radiance texture to E_ind/π: delighting applies
//! it to the captured texture, and relighting ([`bounce`]) once per bounce, so that bounces cost
//! texture reads, not rays.
//!
//! ```
//! use relume_raster::{RasterOptions, rasterize, uv_sphere};
//! use relume_visibility::{Lights, Mode, Occluders, texel_visibility};
//!
//! // A sphere is convex: nothing stands above any of its faces, so no ray is cast.
//! let mesh = uv_sphere(8, 16);
//! let raster = rasterize(&mesh, &RasterOptions::new(32, 16))?;
//! let occluders = Occluders::new(&mesh)?;
//! let vis = texel_visibility(&occluders, &mesh, &raster, &Lights::uniform()?, Mode::On);
//! assert_eq!((vis.stats.traced, vis.stats.rays), (0, 0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod lights;
mod maps;
mod occluders;
mod texels;
mod transport;

pub use crate::lights::{Lights, REMAINDER_CELLS};
pub use crate::maps::{AmbientMaps, ambient_maps};
pub use crate::occluders::{Hit, Occluders, boundary_edges};
pub use crate::texels::{Class, Correction, Mode, Stats, Visibility, texel_visibility};
pub use crate::transport::{
    Bounced, Bounces, CONVERGED, GATHER_DIRECTIONS, MAX_BOUNCES, Transport, TransportStats, bounce,
    gather_stride,
};

/// The error every relume library returns: what it is about, a kind to match on, the facts.
pub use relume_probe::{Error, ErrorKind};
