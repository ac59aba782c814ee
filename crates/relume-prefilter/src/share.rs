//! How much of each normal's irradiance comes from the part of a probe that is least trusted.

use relume_probe::par::prelude::*;
use relume_probe::{HdrImage, Probe, luminance};

use crate::{Error, Rgb, ShIrradiance, Window, sh_from_probe};

/// The E/π of the probe's directions whose reliability is below `below` — for a mirror ball,
/// its badly sampled rim — or `None` when no direction is that unreliable (every mapping but
/// the mirror ball); [`share_of`] turns its luminance and a normal's full E/π into that
/// normal's share.
/// The estimate is smooth, SH order 2 with a Hann window so that a sun on the rim does not
/// ring: it weighs a confidence, it is not itself an irradiance.
pub fn unreliable_part(probe: &Probe, below: f32) -> Result<Option<ShIrradiance>, Error> {
    let g = probe.geometry();
    // Most mappings trust every direction: no pass over their pixels.
    if g.least_reliability() >= below {
        return Ok(None);
    }
    let w = g.width();
    let kept: Vec<bool> = (0..g.len())
        .into_par_iter()
        .map(|i| g.pixel_direction(i % w, i / w).is_some_and(|d| g.reliability(d) < below))
        .collect();
    if !kept.contains(&true) {
        return Ok(None);
    }
    let pixels = probe.image().pixels().iter().zip(&kept).map(|(p, k)| if *k { *p } else { [0.0; 3] });
    let part = HdrImage::new(w, g.height(), pixels.collect())?;
    let part = Probe::new(part, probe.mapping(), probe.world_from_probe())?;
    Ok(Some(sh_from_probe(&part, 2, Window::Hann)?))
}

/// The share of `total`'s luminance that a part of luminance `part` holds, in [0, 1]; all of it
/// when there is none. The part comes as a luminance so that a caller can keep one number per
/// normal until the total is known.
pub fn share_of(part: f32, total: Rgb<f32>) -> f32 {
    let total = luminance(total);
    if total > 0.0 { (part / total).clamp(0.0, 1.0) } else { 1.0 }
}
