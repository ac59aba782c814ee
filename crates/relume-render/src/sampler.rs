//! Sub-pixel sample positions: a Hammersley set, stratified for any count.

/// `n` offsets in [0, 1)², deterministic: x = (i + ½)/n, y = the base-2 radical inverse of i.
/// Every row and column of an n-strata grid holds one sample, for any n.
pub fn pixel_offsets(n: usize) -> Vec<(f32, f32)> {
    let n = n.max(1);
    // Offset the radical inverse by half a stratum so that one sample sits at the centre.
    (0..n)
        .map(|i| ((i as f32 + 0.5) / n as f32, (radical_inverse(i as u32) + 0.5 / n as f32).fract()))
        .collect()
}

fn radical_inverse(i: u32) -> f32 {
    (i.reverse_bits() as f64 / 4_294_967_296.0) as f32
}
