//! The mapping maths: any direction to a pixel and back, for every mapping and size.
#![no_main]

use libfuzzer_sys::fuzz_target;
use relume_probe::{Direction, Geometry, Mapping};

fuzz_target!(|data: &[u8]| {
    if data.len() < 14 {
        return;
    }
    let f = |i: usize| f32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
    let mapping = Mapping::ALL[data[12] as usize % Mapping::ALL.len()];
    let n = 1 + data[13] as usize % 200;
    let (w, h) = mapping.size_for(n);
    let Ok(g) = Geometry::new(mapping, w, h) else { return };
    let Some(d) = Direction::new(glam::Vec3::new(f(0), f(4), f(8))) else { return };
    let (x, y) = g.pixel_of(d);
    assert!(x < w && y < h, "{mapping:?} {w}x{h}: {d:?} -> ({x}, {y})");
    let _ = g.pixel_direction(x, y);
    let _ = g.sample(&relume_probe::HdrImage::filled(w, h, [1.0; 3]), d);
});
