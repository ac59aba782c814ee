//! Merging a bracket: seven photos, decoded from memory, aligned and merged with a recovered
//! response. `RELUME_BENCH_MEGAPIXELS` sets their size (default 2; the target is 7
//! photos of 24 megapixels in 10 s on two cores).

use relume_capture::{Bracket, Exposure, MergeOptions, Photo, merge};

fn main() {
    divan::main();
}

fn photos(megapixels: f64) -> (Vec<Photo>, Vec<Exposure>) {
    let w = ((megapixels * 1e6 * 1.5).sqrt()) as usize;
    let h = (w as f64 / 1.5) as usize;
    let times: Vec<f64> = (0..7).map(|j| (j as f64 * 1.5 - 9.0).exp2()).collect();
    let photos = times
        .iter()
        .map(|t| {
            let codes = (0..w * h * 3)
                .map(|i| {
                    let (x, y) = ((i / 3) % w, (i / 3) / w);
                    let light = 40.0 * (1.0 + (x as f64 * 0.01).sin() * (y as f64 * 0.013).cos()) + 0.01;
                    (255.0 * (light * t).min(1.0).powf(1.0 / 2.2)).round() as u16
                })
                .collect();
            Photo::new(w, h, 8, codes).unwrap()
        })
        .collect();
    (photos, times.into_iter().map(Exposure::seconds).collect())
}

#[divan::bench(sample_count = 3)]
fn merge_seven_photos(bencher: divan::Bencher) {
    let megapixels =
        std::env::var("RELUME_BENCH_MEGAPIXELS").ok().and_then(|v| v.parse().ok()).unwrap_or(2.0);
    let (photos, exposures) = photos(megapixels);
    let names: Vec<String> = (0..photos.len()).map(|i| format!("photo {i}")).collect();
    let load = |i: usize| Ok(photos[i].clone());
    bencher.bench(|| {
        merge(&Bracket { names: &names, exposures: &exposures, load: &load }, &MergeOptions::default())
            .unwrap()
    });
}
