//! Radiance .hdr: relume's own RLE reader, given a valid header so that the scanlines are reached.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = relume_probe::io::hdr::decode(data, "fuzz", 1 << 20);
    let mut framed = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 16 +X 32\n".to_vec();
    framed.extend_from_slice(data);
    let _ = relume_probe::io::hdr::decode(&framed, "fuzz", 1 << 20);
});
