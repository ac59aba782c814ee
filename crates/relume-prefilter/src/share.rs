//! How much of each normal's irradiance comes from the part of a probe that is least trusted.

use relume_probe::par::prelude::*;
use relume_probe::{Direction, Probe, luminance};

use crate::{Error, Irradiance, Rgb, ShIrradiance, Window, sh_from_probe};

/// For each normal, the share of its E/π (in luminance) that comes from probe directions whose
/// reliability is below `below` — for a mirror ball, its badly sampled rim — or `None` when no
/// direction is that unreliable (every mapping but the mirror ball). `irradiance` holds each
/// normal's full E/π. The estimate is smooth, SH order 2 with a Hann window so that a sun on
/// the rim does not ring: it weighs a confidence, it is not itself an irradiance.
pub fn unreliable_share(
    probe: &Probe,
    below: f32,
    normals: &[Direction],
    irradiance: &[Rgb<f32>],
) -> Result<Option<Vec<f32>>, Error> {
    let Some(part) = unreliable_part(probe, below)? else { return Ok(None) };
    let part_e = part.eval_batch(normals);
    Ok(Some(part_e.par_iter().zip(irradiance).map(|(r, e)| share_of(*r, *e)).collect()))
}

/// The E/π of the probe's directions whose reliability is below `below`, as
/// [`unreliable_share`] estimates it, for a caller that takes shares one normal at a time;
/// `None` when no direction is that unreliable.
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

/// The share of `total`'s luminance that `part` holds, in [0, 1]; all of it when there is none.
pub fn share_of(part: Rgb<f32>, total: Rgb<f32>) -> f32 {
    let total = luminance(total);
    if total > 0.0 { (luminance(part) / total).clamp(0.0, 1.0) } else { 1.0 }
}
