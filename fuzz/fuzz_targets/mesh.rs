//! OBJ and glb files through the loaders, then the UV rasteriser.
#![no_main]

use libfuzzer_sys::fuzz_target;
use relume_raster::{LoadOptions, RasterOptions, UvRange, load, rasterize};

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("relume-fuzz-mesh-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let ext = if data.starts_with(b"glTF") { "glb" } else { "obj" };
    let path = dir.join(format!("input.{ext}"));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let options = LoadOptions { max_triangles: 100_000, ..LoadOptions::default() };
    if let Ok(mesh) = load(&path, &options) {
        let _ = rasterize(&mesh, &RasterOptions { uv_range: UvRange::Wrap, ..RasterOptions::new(32, 32) });
    }
});
