//! The film: what each pixel saw, averaged over its samples.

use relume_probe::HdrImage;

/// A rendered image and how much of each pixel the mesh covered.
#[derive(Clone, Debug)]
pub struct Film {
    /// Linear radiance, the mean of each pixel's samples.
    pub image: HdrImage,
    /// Fraction of each pixel's samples that hit the mesh.
    pub coverage: Vec<f32>,
}
