//! Any bytes through the reader every format shares.
#![no_main]

use libfuzzer_sys::fuzz_target;
use relume_probe::io::{ReadOptions, decode_image};

fuzz_target!(|data: &[u8]| {
    let options = ReadOptions { max_pixels: 1 << 20, ..ReadOptions::default() };
    let _ = decode_image(data, "fuzz", &options);
});
