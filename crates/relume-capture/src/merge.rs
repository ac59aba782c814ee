//! Bracketed photos into one HDR image: each photo linearised by the response, divided by its
//! exposure, and averaged with the hat weight, so that each pixel trusts the photos where it
//! is neither dark nor clipped. Photos are decoded two at a time and never held all at once.

use relume_probe::par::prelude::*;
use relume_probe::{Error, ErrorKind, HdrImage, Result};

use crate::align::Bitmaps;
use crate::exposure::{Exposure, all_have_settings};
use crate::photo::Photo;
use crate::response::{self, DEFAULT_LAMBDA, Response, hat};

/// Which response the merge linearises with.
#[derive(Clone, Debug, PartialEq)]
pub enum ResponseChoice {
    /// A known curve: sRGB, linear, or one saved from an earlier recovery.
    Known(Response),
    /// Recovered for 8-bit photos (a JPEG's curve is the camera's secret); linear for 16-bit
    /// ones (a raw converter's TIFF or PNG).
    ByDepth {
        /// The smoothness weight λ, if recovered.
        lambda: f64,
        /// How many patches to sample, if recovered.
        samples: usize,
    },
    /// Debevec–Malik, from this bracket (8-bit photos only).
    Recover {
        /// The smoothness weight λ.
        lambda: f64,
        /// How many pixels to sample.
        samples: usize,
    },
}

impl ResponseChoice {
    /// Recovery with the default λ and a few hundred pixels.
    pub fn recover() -> ResponseChoice {
        ResponseChoice::Recover { lambda: DEFAULT_LAMBDA, samples: DEFAULT_SAMPLES }
    }
}

/// The fewest patches a response is recovered from: one patch fixes no curve.
pub const MIN_SAMPLES: usize = 2;

/// Pixels sampled for the recovery by default: enough for every code to be seen many times.
pub const DEFAULT_SAMPLES: usize = 500;

/// How to merge.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeOptions {
    /// The response.
    pub response: ResponseChoice,
    /// Levels of the alignment pyramid (the largest shift is 2^levels − 1 pixels); 0 does not
    /// align.
    pub align_levels: usize,
}

impl Default for MergeOptions {
    fn default() -> Self {
        MergeOptions { response: ResponseChoice::recover(), align_levels: 6 }
    }
}

/// What merging found.
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    /// Linear radiance, in the longest exposure's linear value per second.
    pub image: HdrImage,
    /// The response used.
    pub response: Response,
    /// Each photo's relative exposure t·ISO/N² (time alone unless every photo has both).
    pub relative: Vec<f64>,
    /// The photo the others were aligned to: the middle exposure.
    pub reference: usize,
    /// Each photo's shift from the reference: its pixel `(x + dx, y + dy)` lands on `(x, y)`.
    pub shifts: Vec<(i32, i32)>,
    /// Pixels sampled to recover the response (0 for a known one).
    pub samples: usize,
    /// What no photo exposed well.
    pub clipping: Clipping,
}

/// Pixels no photo recorded within its range.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Clipping {
    /// Pixels with a channel clipped in every photo that sees them: the value is the largest
    /// lower bound any photo gives, and the true light is more.
    pub clipped: usize,
    /// Pixels with a channel at code 0 in every photo: set to 0.
    pub dark: usize,
    /// The clipped pixels' share of the image's summed luminance, at their lower bounds: the
    /// least of the light that sits where the bracket did not reach.
    pub clipped_share: f64,
    /// Pixels in all.
    pub pixels: usize,
}

/// A bracket to merge: `count` photos, each loaded when asked for (`load(i)`), with their
/// exposures.
pub struct Bracket<'a> {
    /// Names for errors, one per photo.
    pub names: &'a [String],
    /// The exposures, one per photo.
    pub exposures: &'a [Exposure],
    /// Decodes photo `i`.
    pub load: &'a (dyn Fn(usize) -> Result<Photo> + Sync),
}

/// Merges a bracket: aligned to its middle exposure, linearised, and averaged.
pub fn merge(bracket: &Bracket<'_>, options: &MergeOptions) -> Result<Merged> {
    let relative = relative_exposures(bracket)?;
    let reference = middle(&relative);
    let first = (bracket.load)(reference)?;
    let (width, height, bits) = (first.width(), first.height(), first.bits());
    let what = &bracket.names[reference];
    let choice = match options.response {
        ResponseChoice::ByDepth { lambda, samples } if bits == 8 => {
            ResponseChoice::Recover { lambda, samples }
        }
        ResponseChoice::ByDepth { .. } => ResponseChoice::Known(Response::linear(bits)),
        ref other => other.clone(),
    };
    if let ResponseChoice::Known(r) = &choice {
        r.check(bits, what)?;
    } else if bits != 8 {
        return Err(Error::not_supported(
            what,
            "recovering the response needs 8-bit photos; 16-bit ones are usually linear or sRGB",
        ));
    }
    // The reference's grey serves its bitmaps and the recovery's patch candidates.
    let grey = first.grey();
    let bitmaps =
        (options.align_levels > 0).then(|| Bitmaps::new(&grey, width, height, options.align_levels));
    let frame = Frame { width, height, bits, bitmaps, reference };
    let mut seen = vec![Seen::default(); relative.len()];
    let (response, samples, kept, known) = match &choice {
        ResponseChoice::Known(r) => (r.clone(), 0, Some(first), None),
        ResponseChoice::Recover { lambda, samples } | ResponseChoice::ByDepth { lambda, samples } => {
            if *samples < MIN_SAMPLES {
                return Err(Error::parameter(
                    "samples",
                    format!(
                        "the response's recovery needs {MIN_SAMPLES} or more sampled patches, got {samples}"
                    ),
                ));
            }
            let found = sample_bracket(bracket, &frame, (first, &grey), &relative, *samples, &mut seen)?;
            // Copies of one photo, or times in the wrong order, determine no response: say so,
            // not that the solve failed.
            check_distinct(bracket, &seen)?;
            check_order(bracket, &relative, &seen)?;
            check_sampled(found.codes.len(), what)?;
            let response = response::recover(&found.codes, &relative, *lambda)?;
            (response, found.codes.len(), None, Some(found.shifts))
        }
    };
    drop(grey);
    let mut merge = Accumulator::new(width, height);
    let photos = Photos { kept, shifts: known };
    let shifts = accumulate_all(bracket, &frame, photos, (&relative, &response), &mut merge, &mut seen)?;
    check_distinct(bracket, &seen)?;
    check_order(bracket, &relative, &seen)?;
    let (image, clipping) = merge.finish()?;
    Ok(Merged { image, response, relative, reference, shifts, samples, clipping })
}

/// The size, depth and bitmaps of the reference photo, which every other must match.
struct Frame {
    width: usize,
    height: usize,
    bits: u8,
    bitmaps: Option<Bitmaps>,
    reference: usize,
}

impl Frame {
    fn check(&self, photo: &Photo, what: &str) -> Result<()> {
        if (photo.width(), photo.height(), photo.bits()) != (self.width, self.height, self.bits) {
            return Err(Error::new(
                what,
                ErrorKind::SizeMismatch,
                format!(
                    "{}x{} at {} bits, but the bracket's middle exposure is {}x{} at {} bits",
                    photo.width(),
                    photo.height(),
                    photo.bits(),
                    self.width,
                    self.height,
                    self.bits
                ),
            ));
        }
        Ok(())
    }

    fn shift(&self, photo: &Photo, i: usize) -> (i32, i32) {
        match &self.bitmaps {
            Some(reference) if i != self.reference => {
                let levels = reference.level_count();
                reference.shift_of(&Bitmaps::new(&photo.grey(), photo.width(), photo.height(), levels))
            }
            _ => (0, 0),
        }
    }
}

/// The widest span of a bracket's exposures, in stops: a sun through an ND filter and a shadow
/// in a dark room are 30 apart.
const MOST_STOPS: f64 = 40.0;

/// t·ISO/N² of each photo, after checking that there are two or more and that they differ.
fn relative_exposures(bracket: &Bracket<'_>) -> Result<Vec<f64>> {
    let n = bracket.exposures.len();
    if n < 2 || bracket.names.len() != n {
        return Err(Error::invalid("bracket", format!("{n} photo: a bracket needs two exposures or more")));
    }
    for (e, name) in bracket.exposures.iter().zip(bracket.names) {
        e.check(name)?;
    }
    let settings = all_have_settings(bracket.exposures);
    let relative: Vec<f64> = bracket.exposures.iter().map(|e| e.relative(settings)).collect();
    let (lo, hi) = relative.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| (lo.min(r), hi.max(r)));
    if hi / lo < 1.01 {
        return Err(Error::invalid(
            "bracket",
            "every photo has the same exposure: there is no range to merge",
        ));
    }
    if hi / lo > MOST_STOPS.exp2() {
        return Err(Error::invalid(
            "bracket",
            format!(
                "the exposures span {:.0} stops, more than the {MOST_STOPS} any bracket needs",
                (hi / lo).log2()
            ),
        ));
    }
    Ok(relative)
}

/// The photo of the middle exposure.
fn middle(relative: &[f64]) -> usize {
    let mut order: Vec<usize> = (0..relative.len()).collect();
    order.sort_by(|&a, &b| relative[a].total_cmp(&relative[b]));
    order[order.len() / 2]
}

/// What a pass over the photos notes of each, to check the bracket with.
#[derive(Clone, Copy, Default)]
struct Seen {
    digest: u64,
    /// [`Photo::brightness`].
    brightness: f64,
}

impl Seen {
    fn of(photo: &Photo) -> Seen {
        Seen { digest: photo.digest(), brightness: photo.brightness() }
    }
}

/// Refuses a bracket whose photos are all the same pixels, whatever their EXIF says.
fn check_distinct(bracket: &Bracket<'_>, seen: &[Seen]) -> Result<()> {
    if seen.windows(2).all(|w| w[0].digest == w[1].digest) {
        return Err(Error::invalid(
            bracket.names.join(", "),
            "every photo has the same pixels: they are copies of one exposure, not a bracket",
        ));
    }
    Ok(())
}

/// How much darker, as a share of white, a photo of the longer exposure may be than one of the
/// shorter: noise and a shift between them move the mean code by far less, a cloud over the
/// sun between two shots can move it by this much, and times typed in reverse move it by
/// 20% (a two-stop bracket of the capture tests).
const DARKER_BY: f64 = 0.05;

/// Refuses exposures that run against the photos: a longer exposure is never darker, as every
/// camera's response rises. Times typed in the wrong order would merge into a wrong image.
fn check_order(bracket: &Bracket<'_>, relative: &[f64], seen: &[Seen]) -> Result<()> {
    let n = relative.len();
    let pairs = (0..n).flat_map(|a| (0..n).map(move |b| (a, b)));
    // The worst pair: the longer exposure `b` darkest against the shorter `a`.
    let against = pairs
        .filter(|&(a, b)| relative[b] > 1.01 * relative[a])
        .map(|(a, b)| (a, b, seen[a].brightness - seen[b].brightness))
        .filter(|&(.., drop)| drop > DARKER_BY)
        .max_by(|x, y| x.2.total_cmp(&y.2));
    let Some((a, b, _)) = against else { return Ok(()) };
    Err(Error::invalid(
        "bracket",
        format!(
            "{} is darker than {} (mean code {:.0}% against {:.0}% of white), though its exposure is {:.1} stops longer: \
             the exposures are not in the photos' order",
            bracket.names[b],
            bracket.names[a],
            100.0 * seen[b].brightness,
            100.0 * seen[a].brightness,
            (relative[b] / relative[a]).log2()
        ),
    ))
}

/// Refuses a recovery from fewer than two patches: the reference, `what`, is textured at every
/// 5 × 5 patch, or too small, or what is flat is clipped or black in every photo.
fn check_sampled(count: usize, what: &str) -> Result<()> {
    if count >= 2 {
        return Ok(());
    }
    Err(Error::new(
        what,
        ErrorKind::Underdetermined,
        format!(
            "only {count} of its 5 × 5 patches are flat and seen between black and white in some photo; \
             recovering the camera's response needs 2 or more"
        ),
    ))
}

/// Loads photos `a` and `b` side by side.
fn load_pair(bracket: &Bracket<'_>, a: usize, b: Option<usize>) -> (Result<Photo>, Option<Result<Photo>>) {
    relume_probe::par::join(|| (bracket.load)(a), || b.map(|b| (bracket.load)(b)))
}

/// Every photo but `first` (already loaded), two at a time, each passed to `visit` in order.
fn each_photo(
    bracket: &Bracket<'_>,
    skip: Option<usize>,
    mut visit: impl FnMut(usize, Photo) -> Result<()>,
) -> Result<()> {
    let order: Vec<usize> = (0..bracket.exposures.len()).filter(|&i| Some(i) != skip).collect();
    for pair in order.chunks(2) {
        let (a, b) = load_pair(bracket, pair[0], pair.get(1).copied());
        visit(pair[0], a?)?;
        if let Some(b) = b {
            visit(pair[1], b?)?;
        }
    }
    Ok(())
}

/// What the first pass left for the merge: the reference photo, when no recovery needed a
/// first pass, or every photo's shift, when one did.
struct Photos {
    kept: Option<Photo>,
    shifts: Option<Vec<(i32, i32)>>,
}

/// Accumulates every photo.
fn accumulate_all(
    bracket: &Bracket<'_>,
    frame: &Frame,
    Photos { kept, shifts: known }: Photos,
    (relative, response): (&[f64], &Response),
    merge: &mut Accumulator,
    seen: &mut [Seen],
) -> Result<Vec<(i32, i32)>> {
    let top = (0..relative.len()).max_by(|&a, &b| relative[a].total_cmp(&relative[b])).unwrap_or(0);
    let (longest, seconds) = (relative[top], bracket.exposures[top].seconds);
    let mut shifts = vec![(0, 0); relative.len()];
    let mut add = |i: usize, photo: Photo| -> Result<()> {
        frame.check(&photo, &bracket.names[i])?;
        // The first pass, where there was one, found these already.
        shifts[i] = match &known {
            Some(k) => k[i],
            None => {
                seen[i] = Seen::of(&photo);
                frame.shift(&photo, i)
            }
        };
        // Light per second of the longest exposure: its own value over its own time.
        let divisor = (relative[i] / longest * seconds) as f32;
        merge.add(&photo, shifts[i], response, divisor);
        Ok(())
    };
    let skip = kept.as_ref().map(|_| frame.reference);
    if let Some(photo) = kept {
        add(frame.reference, photo)?;
    }
    each_photo(bracket, skip, &mut add)?;
    Ok(shifts)
}

/// Pixels chosen for the recovery, with their codes in every photo.
struct Samples {
    codes: Vec<Vec<[f32; 3]>>,
    /// Every photo's shift, found on the way.
    shifts: Vec<(i32, i32)>,
}

/// Samples the bracket for the recovery: candidate pixels on a grid where the reference is
/// smooth, read in every photo through its shift, then chosen evenly across the scene's range
/// of light.
fn sample_bracket(
    bracket: &Bracket<'_>,
    frame: &Frame,
    (first, grey): (Photo, &[u8]),
    relative: &[f64],
    count: usize,
    seen: &mut [Seen],
) -> Result<Samples> {
    let candidates = candidates(grey, (first.width(), first.height()), count * 40);
    let n = relative.len();
    let mut patches = vec![vec![Patch { mean: [f32::NAN; 3], spread: 0 }; n]; candidates.len()];
    let mut shifts = vec![(0, 0); n];
    let mut read = |i: usize, photo: Photo| -> Result<()> {
        frame.check(&photo, &bracket.names[i])?;
        seen[i] = Seen::of(&photo);
        let shift = frame.shift(&photo, i);
        shifts[i] = shift;
        for (k, &at) in candidates.iter().enumerate() {
            // A patch the shift takes outside this photo is dropped below.
            if let Some(p) = patch_mean(&photo, at, shift) {
                patches[k][i] = p;
            }
        }
        Ok(())
    };
    read(frame.reference, first)?;
    each_photo(bracket, Some(frame.reference), &mut read)?;
    let codes = patches
        .into_iter()
        .filter(|c| c.iter().all(|p| !p.mean[0].is_nan()) && flat_where_best_exposed(c))
        .map(|c| c.iter().map(|p| p.mean).collect())
        .collect();
    Ok(Samples { codes: choose_evenly(codes, relative, count), shifts })
}

/// Half the side of the patches the recovery averages.
const PATCH: i64 = 2;
/// The most a patch's codes may spread (of 255) in any photo before that photo's view of it
/// is dropped.
const PATCH_RANGE: u16 = 12;
/// The most they may spread where the patch is best exposed: noise, not texture.
const FLAT: u16 = 10;

/// The mean codes of the patch about `(x, y)` in the reference, read through `shift`; a
/// channel that clips or reaches 0 anywhere in the patch is its extreme, which carries no
/// weight.
fn patch_mean(photo: &Photo, (x, y): (usize, usize), (dx, dy): (i32, i32)) -> Option<Patch> {
    let (cx, cy) = (x as i64 + i64::from(dx), y as i64 + i64::from(dy));
    let (w, h) = (photo.width() as i64, photo.height() as i64);
    if cx < PATCH || cy < PATCH || cx + PATCH >= w || cy + PATCH >= h {
        return None;
    }
    let max = photo.max_code();
    let (mut sum, mut lo, mut hi) = ([0u32; 3], [max; 3], [0u16; 3]);
    for yy in cy - PATCH..=cy + PATCH {
        for xx in cx - PATCH..=cx + PATCH {
            let p = photo.pixel(xx as usize, yy as usize);
            for c in 0..3 {
                sum[c] += u32::from(p[c]);
                (lo[c], hi[c]) = (lo[c].min(p[c]), hi[c].max(p[c]));
            }
        }
    }
    let count = ((2 * PATCH + 1) * (2 * PATCH + 1)) as f32;
    // A patch flat in the reference can hold texture in another exposure (where the reference
    // clipped or went black); the mean code of a textured patch is not the code of its mean
    // light, so it is left out there.
    let mean = std::array::from_fn(|c| match (lo[c], hi[c]) {
        (_, h) if h == max => f32::from(max),
        (0, _) => 0.0,
        (l, h) if h - l > PATCH_RANGE => f32::from(max),
        _ => sum[c] as f32 / count,
    });
    let spread = (0..3).map(|c| hi[c] - lo[c]).max().unwrap_or(0);
    Some(Patch { mean, spread })
}

/// A patch's mean codes in one photo, and how far its codes spread.
#[derive(Clone, Copy)]
struct Patch {
    mean: [f32; 3],
    spread: u16,
}

/// Whether the patch is flat where it is seen nearest mid-grey: a patch the reference shows
/// clipped or black may hold texture that only another exposure reveals, and texture biases
/// a mean code, as the response is not a straight line.
fn flat_where_best_exposed(patch: &[Patch]) -> bool {
    let best = patch.iter().min_by(|a, b| (a.mean[1] - 128.0).abs().total_cmp(&(b.mean[1] - 128.0).abs()));
    best.is_some_and(|p| p.spread <= FLAT)
}

/// Grid pixels whose 5×5 neighbourhood in the reference varies by at most 4% of the range,
/// so that a pixel's shift error barely changes its codes.
fn candidates(grey: &[u8], (w, h): (usize, usize), wanted: usize) -> Vec<(usize, usize)> {
    let step = (((w * h) as f64 / wanted.max(1) as f64).sqrt() as usize).max(1);
    let mut out = Vec::new();
    for y in (2 + step / 2..h.saturating_sub(2)).step_by(step) {
        for x in (2 + step / 2..w.saturating_sub(2)).step_by(step) {
            let (mut lo, mut hi) = (255u8, 0u8);
            for yy in y - 2..=y + 2 {
                for &g in &grey[yy * w + x - 2..=yy * w + x + 2] {
                    (lo, hi) = (lo.min(g), hi.max(g));
                }
            }
            if u16::from(hi - lo) <= FLAT {
                out.push((x, y));
            }
        }
    }
    out
}

/// Up to `count` samples spread evenly over the log of their light (as the photo that sees
/// each nearest mid-grey estimates it), so that the dim and bright ends are not outnumbered.
fn choose_evenly(codes: Vec<Vec<[f32; 3]>>, relative: &[f64], count: usize) -> Vec<Vec<[f32; 3]>> {
    let estimate = |c: &Vec<[f32; 3]>| -> Option<f64> {
        let usable = (0..c.len()).filter(|&j| c[j][1] > 0.0 && c[j][1] < 255.0);
        let j = usable.min_by(|&a, &b| (c[a][1] - 128.0).abs().total_cmp(&(c[b][1] - 128.0).abs()))?;
        let v = relume_probe::color::srgb_to_linear(c[j][1] / 255.0) as f64;
        Some(v.max(1e-6).ln() - relative[j].ln())
    };
    let scored: Vec<(f64, Vec<[f32; 3]>)> =
        codes.into_iter().filter_map(|c| Some((estimate(&c)?, c))).collect();
    if scored.len() <= count {
        return scored.into_iter().map(|(_, c)| c).collect();
    }
    let (lo, hi) =
        scored.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (s, _)| (a.min(*s), b.max(*s)));
    const BINS: usize = 64;
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); BINS];
    for (k, (s, _)) in scored.iter().enumerate() {
        let b = (((s - lo) / (hi - lo).max(1e-12)) * BINS as f64) as usize;
        bins[b.min(BINS - 1)].push(k);
    }
    let mut chosen = Vec::with_capacity(count);
    let mut round = 0;
    while chosen.len() < count {
        for bin in bins.iter().filter(|b| b.len() > round) {
            // Spread through the bin rather than take its first (top-left) pixels.
            chosen.push(bin[(round * 7919) % bin.len()]);
            if chosen.len() == count {
                break;
            }
        }
        round += 1;
    }
    chosen.sort_unstable();
    chosen.dedup();
    chosen.into_iter().map(|k| scored[k].1.clone()).collect()
}

/// The running weighted sums of one merge.
struct Accumulator {
    width: usize,
    height: usize,
    /// Σ w·value per channel, or while no photo has weighed in, the largest clipped bound.
    sum: Vec<[f32; 3]>,
    weight: Vec<[f32; 3]>,
}

impl Accumulator {
    fn new(width: usize, height: usize) -> Accumulator {
        Accumulator {
            width,
            height,
            sum: vec![[0.0; 3]; width * height],
            weight: vec![[0.0; 3]; width * height],
        }
    }

    /// Adds one photo, moved by `shift`, its values divided by `divisor`.
    fn add(&mut self, photo: &Photo, (dx, dy): (i32, i32), response: &Response, divisor: f32) {
        let (w, h, max) = (self.width as i64, self.height as i64, photo.max_code());
        let mid = max / 2;
        let tables: [Vec<f32>; 3] =
            std::array::from_fn(|c| response.curves[c].iter().map(|v| v / divisor).collect());
        let weights: Vec<f32> = (0..=max).map(|z| hat(z, max)).collect();
        let rows = self.sum.par_chunks_mut(self.width).zip(self.weight.par_chunks_mut(self.width));
        rows.enumerate().for_each(|(y, (sums, weights_out))| {
            let sy = y as i64 + dy as i64;
            if sy < 0 || sy >= h {
                return;
            }
            let row = &photo.codes()[(sy * w * 3) as usize..((sy + 1) * w * 3) as usize];
            for x in 0..w {
                let sx = x + dx as i64;
                if sx < 0 || sx >= w {
                    continue;
                }
                let (s, wt) = (&mut sums[x as usize], &mut weights_out[x as usize]);
                for c in 0..3 {
                    let z = row[(3 * sx) as usize + c];
                    let (k, v) = (weights[z as usize], tables[c][z as usize]);
                    if k > 0.0 {
                        // The first real sample replaces any clipped bound kept so far.
                        if wt[c] == 0.0 {
                            s[c] = 0.0;
                        }
                        s[c] += k * v;
                        wt[c] += k;
                    } else if wt[c] == 0.0 && z > mid {
                        s[c] = s[c].max(v);
                    }
                }
            }
        });
    }

    /// The merged image, and what no photo recorded within its range.
    fn finish(self) -> Result<(HdrImage, Clipping)> {
        let mut clipping = Clipping { pixels: self.width * self.height, ..Clipping::default() };
        let (mut clipped_light, mut all_light) = (0.0f64, 0.0f64);
        let pixels: Vec<[f32; 3]> = self
            .sum
            .iter()
            .zip(&self.weight)
            .map(|(s, w)| {
                let p: [f32; 3] = std::array::from_fn(|c| if w[c] > 0.0 { s[c] / w[c] } else { s[c] });
                let light = f64::from(relume_probe::luminance(p));
                all_light += light;
                if (0..3).any(|c| w[c] == 0.0 && s[c] > 0.0) {
                    clipping.clipped += 1;
                    clipped_light += light;
                } else if (0..3).any(|c| w[c] == 0.0) {
                    clipping.dark += 1;
                }
                p
            })
            .collect();
        clipping.clipped_share = if all_light > 0.0 { clipped_light / all_light } else { 0.0 };
        Ok((HdrImage::new(self.width, self.height, pixels)?, clipping))
    }
}
