//! Any evaluator tabulated on a small cube map and read back bilinearly: the cost of a lookup
//! no longer depends on the method, which pays when a texture has many more normals than the
//! table has texels. Irradiance is a cosine-convolved, smooth function, so a coarse table holds it.

use relume_probe::{Direction, Mapping, Probe, Rotation};

use crate::{Error, Irradiance, Rgb, bake};

/// E/π tabulated on an OpenEXR cube strip of `face × face` texels per face.
pub struct TableIrradiance {
    table: Probe,
}

/// The table's face sizes, in texels a side: from the fewest that interpolate to a
/// cube map's largest usual face.
pub const FACES: std::ops::RangeInclusive<usize> = 2..=1024;

impl TableIrradiance {
    /// Evaluates `inner` at every texel centre of a cube map with faces of `face` texels.
    pub fn new(inner: &dyn Irradiance, face: usize) -> Result<TableIrradiance, Error> {
        if !FACES.contains(&face) {
            return Err(Error::parameter(
                "face",
                format!("a table face needs {} to {} texels a side, not {face}", FACES.start(), FACES.end()),
            ));
        }
        let image = bake(inner, Mapping::CubeStrip, face, 6 * face)?;
        Ok(TableIrradiance { table: Probe::new(image, Mapping::CubeStrip, Rotation::IDENTITY)? })
    }
}

impl Irradiance for TableIrradiance {
    fn eval(&self, n: Direction) -> Rgb<f32> {
        self.table.radiance(n)
    }
}
