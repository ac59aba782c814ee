//! How much of each normal's irradiance comes from the part of a probe that is least trusted.

use relume_probe::{Probe, luminance};

use crate::{Error, Rgb, ShIrradiance, Window, sh_from_probe};

/// The E/π of the probe's directions whose reliability is below `below` — for a mirror ball,
/// its badly sampled rim — or `None` when no direction is that unreliable (every mapping but
/// the mirror ball); [`share_of`] turns its luminance and a normal's full E/π into that
/// normal's share.
/// The estimate is smooth, SH order 2 with a Hann window so that a sun on the rim does not
/// ring: it weighs a confidence, it is not itself an irradiance.
pub fn unreliable_part(probe: &Probe, below: f32) -> Result<Option<ShIrradiance>, Error> {
    let g = probe.geometry();
    let (w, h) = (g.width(), g.height());
    let mut part = probe.image().clone();
    let mut any = false;
    for y in 0..h {
        for x in 0..w {
            let keep = g.pixel_direction(x, y).is_some_and(|d| g.reliability(d) < below);
            any |= keep;
            if !keep {
                part.set(x, y, [0.0; 3]);
            }
        }
    }
    if !any {
        return Ok(None);
    }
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
