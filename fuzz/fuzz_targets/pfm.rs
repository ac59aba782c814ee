//! Portable float maps, with and without a plausible header.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = relume_probe::io::pfm::decode(data, "fuzz", 1 << 20);
    let mut framed = b"PF\n7 3\n-1.0\n".to_vec();
    framed.extend_from_slice(data);
    let _ = relume_probe::io::pfm::decode(&framed, "fuzz", 1 << 20);
});
