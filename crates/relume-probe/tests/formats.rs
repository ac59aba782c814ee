//! File formats: round trips, hand-built files with known contents, and malformed input.

use std::io::Cursor;
use std::path::PathBuf;

use proptest::prelude::*;
use relume_probe::color::Chromaticities;
use relume_probe::io::{self, ChromaticityPolicy, PixelType, ReadOptions, WriteOptions};
use relume_probe::{ErrorKind, HdrImage, Mapping};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relume-formats-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn decode(bytes: &[u8]) -> relume_probe::Result<HdrImage> {
    io::decode_image(bytes, "test", &ReadOptions::default()).map(|l| l.image)
}

fn gradient(w: usize, h: usize) -> HdrImage {
    HdrImage::from_fn(w, h, |x, y| {
        [0.01 + x as f32 * 0.37, 5.0 * (y as f32 + 1.0), 1e-3 * (x * y) as f32 + 100.0]
    })
}

fn rgbe_header(extra: &str, w: usize, h: usize) -> Vec<u8> {
    format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n{extra}\n-Y {h} +X {w}\n").into_bytes()
}

#[test]
fn hdr_round_trip_keeps_rgbe_precision() {
    let img = gradient(300, 7);
    let mut bytes = Vec::new();
    io::hdr::encode(&img, &mut bytes).unwrap();
    let back = decode(&bytes).unwrap();
    for (a, b) in img.pixels().iter().zip(back.pixels()) {
        let m = a[0].max(a[1]).max(a[2]);
        for c in 0..3 {
            // One RGBE step is max/128 at worst; decoding at the step's centre halves that.
            assert!((a[c] - b[c]).abs() <= m / 256.0 + 1e-6, "{a:?} vs {b:?}");
        }
    }
}

#[test]
fn hdr_known_bytes_decode_like_radiance() {
    // (128, 64, 32, 129): 2^(129−136) = 1/128, and Radiance decodes at the step centre (+½).
    let mut flat = rgbe_header("", 2, 1);
    flat.extend_from_slice(&[128, 64, 32, 129, 0, 0, 0, 0]);
    let img = decode(&flat).unwrap();
    assert_eq!(img.get(0, 0), [128.5 / 128.0, 64.5 / 128.0, 32.5 / 128.0]);
    assert_eq!(img.get(1, 0), [0.0; 3]);
}

#[test]
fn hdr_exposure_divides_pixel_values() {
    let mut bytes = rgbe_header("EXPOSURE=2\nEXPOSURE=4\n", 1, 1);
    bytes.extend_from_slice(&[128, 128, 128, 129]);
    let img = decode(&bytes).unwrap();
    assert!((img.get(0, 0)[0] - 128.5 / 128.0 / 8.0).abs() < 1e-7);
}

#[test]
fn hdr_primaries_are_reported_and_converted() {
    // Rec.2020 primaries: a red and a green pixel, (128, 0, 0, 129) and (0, 128, 0, 129).
    let mut bytes = rgbe_header("PRIMARIES= 0.708 0.292 0.170 0.797 0.131 0.046 0.3127 0.3290\n", 2, 1);
    bytes.extend_from_slice(&[128, 0, 0, 129, 0, 128, 0, 129]);
    let read = |chromaticities| {
        let options = ReadOptions { chromaticities, ..ReadOptions::default() };
        io::decode_image(&bytes, "bt2020.hdr", &options).unwrap()
    };
    let kept = read(ChromaticityPolicy::Keep);
    assert!(!kept.chromaticities.unwrap().is_rec709());
    assert!(kept.warnings.iter().any(|w| w.contains("not Rec.709")), "{:?}", kept.warnings);
    // Radiance decodes a code at its step's centre, so a 0 mantissa is half a step.
    let (one, half) = (128.5 / 128.0, 0.5 / 128.0);
    assert_eq!((kept.image.get(0, 0), kept.image.get(1, 0)), ([one, half, half], [half, one, half]));
    // The published BT.2020 → BT.709 matrix (ITU-R BT.2087), row by row.
    let m = [[1.6605, -0.5876, -0.0728], [-0.1246, 1.1329, -0.0083], [-0.0182, -0.1006, 1.1187]];
    let converted = read(ChromaticityPolicy::ConvertToRec709);
    for (x, stored) in [[one, half, half], [half, one, half]].iter().enumerate() {
        let got = converted.image.get(x, 0);
        for (c, row) in m.iter().enumerate() {
            let want: f32 = row.iter().zip(stored).map(|(a, b)| a * b).sum();
            assert!((got[c] - want).abs() < 2e-3, "pixel {x}: {got:?}");
        }
    }
    // Photoshop's placeholder, as in every Poly Haven .hdr, names no primaries and says nothing;
    // another set that names no colour space is a warning; both read as Rec.709.
    for (line, warned) in
        [("PRIMARIES=0 0 0 0 0 0 0 0\n", false), ("PRIMARIES=0.3 0.3 0.3 0.3 0.3 0.3 0.3 0.3\n", true)]
    {
        let mut bytes = rgbe_header(line, 1, 1);
        bytes.extend_from_slice(&[128, 0, 0, 129]);
        let options =
            ReadOptions { chromaticities: ChromaticityPolicy::ConvertToRec709, ..ReadOptions::default() };
        let read = io::decode_image(&bytes, "photoshop.hdr", &options).unwrap();
        assert!(read.chromaticities.is_none() && read.image.get(0, 0) == [one, half, half], "{line}");
        assert_eq!(read.warnings.iter().any(|w| w.contains("describe no colour space")), warned, "{line}");
    }
    // No PRIMARIES line is taken as Rec.709; a short line is refused.
    let one_pixel = |extra: &str| [rgbe_header(extra, 1, 1), vec![128, 0, 0, 129]].concat();
    let plain = io::decode_image(&one_pixel(""), "plain.hdr", &ReadOptions::default()).unwrap();
    assert!(plain.chromaticities.is_none() && plain.warnings.is_empty());
    let short =
        io::decode_image(&one_pixel("PRIMARIES= 0.708 0.292\n"), "short.hdr", &ReadOptions::default());
    assert!(short.unwrap_err().to_string().contains("bad PRIMARIES"));
}

#[test]
fn hdr_flat_and_rle_scanlines_agree_with_the_image_crate() {
    // Our RLE writer's output, and a flat copy, both decode as `image` decodes them.
    let img = gradient(64, 5);
    let mut rle = Vec::new();
    io::hdr::encode(&img, &mut rle).unwrap();
    let mut flat = rgbe_header("", 64, 5);
    for y in 0..5 {
        for x in 0..64 {
            flat.extend_from_slice(&io::hdr::to_rgbe(img.get(x, y)));
        }
    }
    let a = decode(&rle).unwrap();
    let b = decode(&flat).unwrap();
    assert_eq!(a, b);
    let theirs = image::load_from_memory_with_format(&rle, image::ImageFormat::Hdr).unwrap().into_rgb32f();
    for (ours, t) in a.pixels().iter().zip(theirs.pixels()) {
        let m = t.0[0].max(t.0[1]).max(t.0[2]);
        for c in 0..3 {
            // `image` decodes at the step's bottom, Radiance at its centre: at most half a step apart.
            assert!(ours[c] >= t.0[c] && ours[c] - t.0[c] <= m / 128.0 * 0.5 + 1e-6);
        }
    }
}

#[test]
fn hdr_old_style_runs_repeat_the_previous_pixel() {
    let mut bytes = rgbe_header("", 5, 1);
    bytes.extend_from_slice(&[100, 50, 25, 130, 1, 1, 1, 4]);
    let img = decode(&bytes).unwrap();
    assert_eq!(img.get(4, 0), img.get(0, 0));
}

#[test]
fn hdr_truncated_files_are_errors() {
    let img = gradient(64, 16);
    let mut rle = Vec::new();
    io::hdr::encode(&img, &mut rle).unwrap();
    for cut in [rle.len() - 1, rle.len() - 100, rle.len() / 2, 40] {
        let err = decode(&rle[..cut]).unwrap_err();
        // Cut inside a run, the data left over reads as a corrupt run; elsewhere it just ends.
        assert!(matches!(err.kind(), ErrorKind::Truncated | ErrorKind::Invalid), "{err}");
        assert!(err.to_string().contains("truncated") || err.to_string().contains("run-length"), "{err}");
    }
    let mut flat = rgbe_header("", 4, 2);
    flat.extend_from_slice(&[1, 2, 3, 128].repeat(7));
    assert!(decode(&flat).unwrap_err().to_string().contains("truncated"));
}

#[test]
fn hdr_absurd_and_bad_headers_are_refused() {
    let mut huge = rgbe_header("", 1_000_000, 1_000_000);
    huge.extend_from_slice(&[0; 64]);
    assert_eq!(decode(&huge).unwrap_err().kind(), ErrorKind::TooLarge);
    let neg = b"#?RADIANCE\n\n-Y -5 +X 4\n".to_vec();
    assert!(decode(&neg).is_err());
    let garbage = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\nhello\n".to_vec();
    assert!(decode(&garbage).unwrap_err().to_string().contains("resolution"));
    let xyze = b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 1 +X 1\n\0\0\0\0".to_vec();
    assert_eq!(decode(&xyze).unwrap_err().kind(), ErrorKind::NotSupported);
    // The header's blank line left out: said so, not that the header is truncated.
    let unended = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n-Y 1 +X 1\n\0\0\0\0".to_vec();
    assert!(decode(&unended).unwrap_err().to_string().contains("no blank line ends the header"));
}

#[test]
fn hdr_bottom_up_files_are_flipped() {
    let mut bytes = b"#?RADIANCE\n\n+Y 2 +X 1\n".to_vec();
    bytes.extend_from_slice(&[128, 0, 0, 129, 0, 128, 0, 129]);
    let img = decode(&bytes).unwrap();
    // The first stored row is the bottom one.
    assert!(img.get(0, 1)[0] > 0.5 && img.get(0, 0)[1] > 0.5);
}

#[test]
fn pfm_reads_either_byte_order_bottom_up() {
    // 1×2 colour, big-endian (positive scale): bottom row first.
    let mut be = b"PF\n1 2\n1.0\n".to_vec();
    for v in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
        be.extend_from_slice(&v.to_be_bytes());
    }
    let img = decode(&be).unwrap();
    assert_eq!(img.get(0, 1), [1.0, 2.0, 3.0]);
    assert_eq!(img.get(0, 0), [4.0, 5.0, 6.0]);
    // Greyscale, little-endian.
    let mut le = b"Pf\n2 1\n-1.0\n".to_vec();
    for v in [0.25f32, 8.0] {
        le.extend_from_slice(&v.to_le_bytes());
    }
    let img = decode(&le).unwrap();
    assert_eq!(img.get(1, 0), [8.0; 3]);
}

#[test]
fn pfm_bad_headers_and_truncation_are_errors() {
    let short = b"PF\n4 4\n-1.0\n\0\0\0\0".to_vec();
    assert!(decode(&short).unwrap_err().to_string().contains("truncated"));
    assert!(decode(b"PF\n4 -4\n-1.0\n").is_err());
    assert!(decode(b"PF\n4 4\n0\n").unwrap_err().to_string().contains("scale"));
    assert_eq!(decode(b"PF\n99999999 99999999\n-1.0\n").unwrap_err().kind(), ErrorKind::TooLarge);
}

#[test]
fn exr_round_trip_in_float_and_half_with_envmap() {
    let dir = temp_dir("exr");
    let img = gradient(64, 32);
    for (pixel_type, tol) in [(PixelType::F32, 0.0), (PixelType::F16, 1e-3)] {
        let path = dir.join(format!("{pixel_type:?}.exr"));
        io::write_image(
            &path,
            &img,
            &WriteOptions { pixel_type, mapping: Some(Mapping::LatLong), ..WriteOptions::default() },
        )
        .unwrap();
        let loaded = io::read_image(&path, &ReadOptions::default()).unwrap();
        assert_eq!(loaded.envmap, Some(Mapping::LatLong));
        for (a, b) in img.pixels().iter().zip(loaded.image.pixels()) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= tol * a[c].abs(), "{a:?} {b:?}");
            }
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn every_single_image_mapping_reads_back_from_exr_as_written() {
    use exr::meta::attribute::{AttributeValue, Text};
    let dir = temp_dir("exr-mappings");
    for mapping in Mapping::ALL.into_iter().filter(|m| *m != Mapping::CubeFaces) {
        let (w, h) = mapping.size_for(8);
        let path = dir.join(format!("{}.exr", mapping.name()));
        let options = WriteOptions { mapping: Some(mapping), ..WriteOptions::default() };
        io::write_image(&path, &HdrImage::filled(w, h, [1.0; 3]), &options).unwrap();
        // A square is a ball or an angular map, which the shape alone cannot tell apart.
        assert_eq!(io::read_image(&path, &ReadOptions::default()).unwrap().envmap, Some(mapping));
        // What the exr crate reads: OpenEXR's envmap where it has a value, a text attribute
        // for the rest.
        let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
        let layer = &meta.headers[0].own_attributes;
        let named = layer.other.get(&Text::from("relumeMapping"));
        match mapping {
            Mapping::LatLong | Mapping::CubeStrip => {
                assert!(layer.environment_map.is_some() && named.is_none())
            }
            _ => assert_eq!(named, Some(&AttributeValue::Text(Text::from(mapping.name()))), "{mapping:?}"),
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// A map's convention other than OpenEXR's is a text attribute the exr crate reads, and reads
/// back; OpenEXR's writes none, as the files of the crate's own writer have none.
#[test]
fn a_convention_other_than_openexr_s_reads_back_as_written() {
    use exr::meta::attribute::{AttributeValue, Text};
    use relume_probe::LatLongConvention;
    let dir = temp_dir("exr-conventions");
    for convention in [LatLongConvention::OpenExr, LatLongConvention::Blender, LatLongConvention::ThreeJs] {
        let path = dir.join(format!("{}.exr", convention.name()));
        let options = WriteOptions { mapping: Some(Mapping::LatLong), convention, ..WriteOptions::default() };
        io::write_image(&path, &HdrImage::filled(16, 8, [1.0; 3]), &options).unwrap();
        let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
        let recorded = meta.headers[0].own_attributes.other.get(&Text::from("relumeConvention"));
        let read = io::read_image(&path, &ReadOptions::default()).unwrap().convention;
        match convention {
            LatLongConvention::OpenExr => assert!(recorded.is_none() && read.is_none()),
            _ => {
                assert_eq!(recorded, Some(&AttributeValue::Text(Text::from(convention.name()))));
                assert_eq!(read, Some(convention));
            }
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// The file exr's own writer makes of `image` with relume's header: ZIP16 scanlines, the
/// `envmap` attribute, relume as the software.
fn exr_crate_file(image: &HdrImage, pixel_type: PixelType, envmap: bool) -> Vec<u8> {
    use exr::prelude::*;
    let attributes = LayerAttributes {
        environment_map: envmap.then_some(exr::meta::attribute::EnvironmentMap::LatitudeLongitude),
        software_name: Some(Text::from("relume")),
        ..LayerAttributes::default()
    };
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let size = (image.width(), image.height());
    let mut out = Cursor::new(Vec::new());
    let at = |pos: Vec2<usize>| image.get(pos.x(), pos.y());
    match pixel_type {
        PixelType::F32 => {
            let channels = SpecificChannels::rgb(|pos| {
                let p = at(pos);
                (p[0], p[1], p[2])
            });
            Image::from_layer(Layer::new(size, attributes, encoding, channels)).write().to_buffered(&mut out)
        }
        PixelType::F16 => {
            let channels = SpecificChannels::rgb(|pos| {
                let p = at(pos);
                (f16::from_f32(p[0]), f16::from_f32(p[1]), f16::from_f32(p[2]))
            });
            Image::from_layer(Layer::new(size, attributes, encoding, channels)).write().to_buffered(&mut out)
        }
    }
    .unwrap();
    out.into_inner()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// relume lays out and compresses the blocks itself, in parallel: the file must be the
    /// one the exr crate writes, byte for byte, at any size (a last block of fewer than 16
    /// lines included) and in either sample type.
    #[test]
    fn exr_files_are_what_the_exr_crate_writes(w in 1usize..90, h in 1usize..70, half: bool, envmap: bool) {
        let dir = temp_dir(&format!("exr_bytes_{w}_{h}_{half}_{envmap}"));
        let image = gradient(w, h);
        let pixel_type = if half { PixelType::F16 } else { PixelType::F32 };
        let mapping = envmap.then_some(Mapping::LatLong);
        let path = dir.join("out.exr");
        io::write_image(&path, &image, &WriteOptions { pixel_type, mapping, ..WriteOptions::default() }).unwrap();
        let ours = std::fs::read(&path).unwrap();
        std::fs::remove_dir_all(dir).unwrap();
        prop_assert!(ours == exr_crate_file(&image, pixel_type, envmap));
    }
}

/// Sizes from headers held in memory, as a container such as a .glb carries its images: files
/// the exr and image crates wrote, and what is not an image refused, not a panic.
#[test]
fn image_sizes_read_from_bytes_in_memory() {
    let exr = exr_crate_file(&gradient(37, 11), PixelType::F16, false);
    let mut png = Cursor::new(Vec::new());
    image::RgbImage::new(23, 5).write_to(&mut png, image::ImageFormat::Png).unwrap();
    let mut jpeg = Cursor::new(Vec::new());
    image::RgbImage::new(9, 17).write_to(&mut jpeg, image::ImageFormat::Jpeg).unwrap();
    let cases = [
        (exr.as_slice(), io::Format::Exr, 37, 11),
        (png.get_ref().as_slice(), io::Format::Png, 23, 5),
        (jpeg.get_ref().as_slice(), io::Format::Jpeg, 9, 17),
        (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 3 +X 640\n".as_slice(), io::Format::Hdr, 640, 3),
    ];
    for (bytes, format, w, h) in cases {
        assert_eq!(io::decode_dimensions(bytes, "in memory").unwrap(), (format, w, h), "{format:?}");
    }
    for bytes in [&b""[..], b"not an image", &png.get_ref()[..12], &exr[..20]] {
        assert!(io::decode_dimensions(bytes, "in memory").is_err(), "{bytes:?}");
    }
}

/// TIFF as the image crate writes it, as texture exports store it: 8- and 16-bit samples are
/// sRGB codes, decoded as a PNG's are; float samples are linear light, kept as stored, above 1
/// included, and the file is HDR.
#[test]
fn tiff_reads_as_srgb_codes_or_linear_floats() {
    use relume_probe::color::srgb_to_linear;
    let encode = |image: image::DynamicImage| {
        let mut bytes = Cursor::new(Vec::new());
        image.write_to(&mut bytes, image::ImageFormat::Tiff).unwrap();
        bytes.into_inner()
    };
    let eight = encode(image::RgbImage::from_pixel(4, 2, image::Rgb([128, 64, 255])).into());
    let sixteen = encode(image::ImageBuffer::from_pixel(4, 2, image::Rgb([32768u16, 0, 65535])).into());
    let float = encode(image::Rgb32FImage::from_pixel(4, 2, image::Rgb([3.5f32, 0.25, 1e4])).into());
    let read = |bytes: &[u8]| io::decode_image(bytes, "in memory", &ReadOptions::default()).unwrap();
    let (e, s, f) = (read(&eight), read(&sixteen), read(&float));
    let codes = |c: [f32; 3], scale: f32| c.map(|v| srgb_to_linear(v / scale));
    assert_eq!(e.image.get(3, 1), codes([128.0, 64.0, 255.0], 255.0));
    assert_eq!(s.image.get(0, 0), codes([32768.0, 0.0, 65535.0], 65535.0));
    assert_eq!(f.image.get(2, 1), [3.5, 0.25, 1e4]);
    assert_eq!((e.format, s.format, f.format), (io::Format::Tiff, io::Format::Tiff, io::Format::TiffFloat));
    assert!(f.format.is_hdr() && !e.format.is_hdr());
    // Cut short, it is truncated, as a PNG is; neither is taken for a corrupt file.
    let mut png = Cursor::new(Vec::new());
    let noise =
        image::RgbImage::from_fn(64, 64, |x, y| image::Rgb([((x * 37) ^ (y * 11)) as u8, (x * y) as u8, 7]));
    noise.write_to(&mut png, image::ImageFormat::Png).unwrap();
    for (cut, name) in
        [(&float[..float.len() * 2 / 3], "tiff"), (&png.get_ref()[..png.get_ref().len() / 2], "png")]
    {
        let e = io::decode_image(cut, "in memory", &ReadOptions::default()).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated, "{name}: {e}");
    }
    // Its size is read from the header, and its maximum is clipped light in integers only.
    assert_eq!(io::decode_dimensions(&float, "in memory").unwrap(), (io::Format::Tiff, 4, 2));
    assert!(e.warnings.iter().any(|w| w.contains("clipped")) && f.warnings.is_empty());
}

/// A probe tall enough for several groups of blocks.
#[test]
fn a_large_exr_is_what_the_exr_crate_writes() {
    let dir = temp_dir("exr_bytes_large");
    let image = gradient(1030, 1100);
    for pixel_type in [PixelType::F32, PixelType::F16] {
        let path = dir.join("out.exr");
        io::write_image(&path, &image, &WriteOptions { pixel_type, ..WriteOptions::default() }).unwrap();
        assert!(std::fs::read(&path).unwrap() == exr_crate_file(&image, pixel_type, false), "{pixel_type:?}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// A file of several 4 MiB pieces, which the reader reads side by side, reads back whole.
#[test]
fn a_large_file_reads_back_exactly() {
    let dir = temp_dir("large_pfm");
    let path = dir.join("large.pfm");
    let image = gradient(1100, 1000);
    io::write_image(&path, &image, &WriteOptions::default()).unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() > 3 << 22);
    let loaded = io::read_image(&path, &ReadOptions::default()).unwrap().image;
    assert!(loaded.pixels() == image.pixels());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_sun_brighter_than_half_can_hold_is_refused_not_written_as_infinity() {
    let dir = temp_dir("half_sun");
    let mut img = HdrImage::filled(16, 8, [1.0; 3]);
    img.pixels_mut()[5] = [1.0e5, 9.0e4, 7.0e4];
    let half = dir.join("half.exr");
    let options = WriteOptions { pixel_type: PixelType::F16, ..WriteOptions::default() };
    let message = io::write_image(&half, &img, &options).unwrap_err().to_string();
    assert!(message.contains("half.exr") && message.contains("65504"), "{message}");
    assert!(!half.exists());
    // Float holds it, and 65504 itself still fits in half.
    io::write_image(&dir.join("float.exr"), &img, &WriteOptions::default()).unwrap();
    img.pixels_mut()[5] = [65504.0; 3];
    io::write_image(&half, &img, &options).unwrap();
    assert_eq!(io::read_image(&half, &ReadOptions::default()).unwrap().image.pixels()[5], [65504.0; 3]);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn exr_chromaticities_are_reported_and_converted() {
    use exr::prelude::*;
    let dir = temp_dir("chroma");
    let path = dir.join("p3.exr");
    // Display P3 (D65) primaries.
    let layer = Layer::new(
        (2, 1),
        LayerAttributes::default(),
        Encoding::UNCOMPRESSED,
        SpecificChannels::rgb(
            |p: Vec2<usize>| {
                if p.x() == 0 { (1.0f32, 0.0f32, 0.0f32) } else { (0.0, 1.0, 0.0) }
            },
        ),
    );
    let mut image = Image::from_layer(layer);
    image.attributes.chromaticities = Some(exr::meta::attribute::Chromaticities {
        red: Vec2(0.680, 0.320),
        green: Vec2(0.265, 0.690),
        blue: Vec2(0.150, 0.060),
        white: Vec2(0.3127, 0.3290),
    });
    image.write().to_file(&path).unwrap();
    let kept = io::read_image(&path, &ReadOptions::default()).unwrap();
    assert!(!kept.chromaticities.unwrap().is_rec709());
    assert!(kept.warnings.iter().any(|w| w.contains("not Rec.709")));
    assert_eq!(kept.image.get(0, 0), [1.0, 0.0, 0.0]);
    let converted = io::read_image(
        &path,
        &ReadOptions { chromaticities: ChromaticityPolicy::ConvertToRec709, ..ReadOptions::default() },
    )
    .unwrap();
    // Published P3-D65 → sRGB matrix: first column (1.2249, −0.0420, −0.0197), second (−0.2247, 1.0419, −0.0786).
    let red = converted.image.get(0, 0);
    let green = converted.image.get(1, 0);
    for (got, want) in
        red.iter().zip([1.2249, -0.0420, -0.0197]).chain(green.iter().zip([-0.2247, 1.0419, -0.0786]))
    {
        assert!((got - want).abs() < 2e-3, "{red:?} {green:?}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bradford_adapts_d50_to_d65_as_published() {
    // Rec.709 primaries with a D50 white: the matrix is then exactly the Bradford adaptation
    // D50 → D65 conjugated into Rec.709 RGB. Its action on white must give D65 white (1, 1, 1).
    let d50 = Chromaticities { white: [0.3457, 0.3585], ..Chromaticities::REC709 };
    let m = d50.to_rec709_matrix().unwrap();
    let white = m * glam::DVec3::ONE;
    assert!((white - glam::DVec3::ONE).abs().max_element() < 1e-9, "{white}");
    assert!(Chromaticities::REC709.to_rec709_matrix().unwrap().abs_diff_eq(glam::DMat3::IDENTITY, 1e-12));
}

#[test]
fn ldr_is_srgb_decoded_and_clipping_is_reported() {
    let mut png = Vec::new();
    image::RgbImage::from_raw(2, 1, vec![128, 128, 128, 255, 0, 10])
        .unwrap()
        .write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let loaded = io::decode_image(&png, "t.png", &ReadOptions::default()).unwrap();
    // sRGB 128/255 is 0.2158 linear.
    assert!((loaded.image.get(0, 0)[0] - 0.21586).abs() < 1e-4);
    assert!(loaded.warnings.iter().any(|w| w.contains("1 pixels are clipped")));
}

#[test]
fn garbage_empty_and_directories_are_errors_naming_the_file() {
    let dir = temp_dir("bad");
    let empty = dir.join("empty.exr");
    std::fs::write(&empty, b"").unwrap();
    let err = io::read_image(&empty, &ReadOptions::default()).unwrap_err().to_string();
    assert!(err.contains("empty.exr") && err.contains("empty file"), "{err}");
    let random = dir.join("random.exr");
    std::fs::write(&random, [0x76, 0x2f, 0x31, 0x01, 9, 9, 9, 9, 1, 2, 3]).unwrap();
    let err = io::read_image(&random, &ReadOptions::default()).unwrap_err().to_string();
    assert!(err.contains("random.exr"), "{err}");
    let err = io::read_image(&dir, &ReadOptions::default()).unwrap_err().to_string();
    assert!(err.contains("directory"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn failed_writes_leave_nothing_behind() {
    let dir = temp_dir("atomic");
    let path = dir.join("out.exr");
    std::fs::write(&path, b"keep me").unwrap();
    let r = io::write_atomically(&path, |_| Err("boom".into()));
    assert!(r.is_err());
    assert_eq!(std::fs::read(&path).unwrap(), b"keep me");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no temporary file left");
    let mut nan = HdrImage::filled(2, 2, [1.0; 3]);
    nan.set(1, 1, [f32::NAN, 0.0, 0.0]);
    assert!(io::write_image(&dir.join("nan.hdr"), &nan, &WriteOptions::default()).is_err());
    assert!(!dir.join("nan.hdr").exists());
    std::fs::remove_dir_all(dir).unwrap();
}

/// A FIFO as the output is written into and stays a FIFO, since a rename would replace the
/// node; a symlink stays a symlink and its target is written.
#[cfg(unix)]
#[test]
fn a_fifo_or_a_symlink_as_the_output_stays_and_gets_the_image() {
    use std::os::unix::fs::FileTypeExt;
    let dir = temp_dir("streams");
    let image = HdrImage::from_fn(8, 4, |x, y| [x as f32, y as f32, 0.5]);
    let fifo = dir.join("fifo.pfm");
    let reader = relume_testkit::fifo::reader(&fifo);
    io::write_image(&fifo, &image, &WriteOptions::default()).unwrap();
    let copy = dir.join("copy.pfm");
    std::fs::write(&copy, reader.read()).unwrap();
    assert_eq!(io::read_image(&copy, &ReadOptions::default()).unwrap().image, image);
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    let (target, link) = (dir.join("target.pfm"), dir.join("link.pfm"));
    std::fs::write(&target, b"old").unwrap();
    std::os::unix::fs::symlink(&target, &link).unwrap();
    io::write_image(&link, &image, &WriteOptions::default()).unwrap();
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert_eq!(io::read_image(&target, &ReadOptions::default()).unwrap().image, image);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_pixels_are_counted_with_the_first_position() {
    let mut img = HdrImage::filled(4, 3, [1.0; 3]);
    img.set(2, 1, [f32::NAN, 0.0, 0.0]);
    img.set(0, 2, [f32::INFINITY, 0.0, 0.0]);
    img.set(3, 2, [-1.0, 0.0, 0.0]);
    let err = img.check_radiance("p.hdr").unwrap_err().to_string();
    assert!(err.contains("3 bad pixels") && err.contains("x=2, y=1"), "{err}");
    assert_eq!(img.sanitize(), 3);
    assert!(img.check_radiance("p.hdr").is_ok());
}

/// A PFM's bytes from the definition: stored value `k` (row-major from the bottom row, channel
/// fastest) is `k / 2 + offset`, in either byte order.
fn pfm_bytes(w: usize, h: usize, grey: bool, big: bool, offset: f32) -> Vec<u8> {
    let channels = if grey { 1 } else { 3 };
    let mut bytes =
        format!("{}\n{w} {h}\n{}\n", if grey { "Pf" } else { "PF" }, if big { "1.0" } else { "-1.0" })
            .into_bytes();
    for k in 0..w * h * channels {
        let v = k as f32 * 0.5 + offset;
        bytes.extend_from_slice(&if big { v.to_be_bytes() } else { v.to_le_bytes() });
    }
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// A PFM file, colour or grey, either byte order, narrow or wide enough to be read in
    /// several bands of rows, holds what its bytes say, its first stored row at the bottom; read
    /// from memory or from its file alike, and a file cut short is refused by name.
    #[test]
    fn pfm_files_read_back_what_their_bytes_say(
        w in prop_oneof![1usize..40, 2900usize..3100],
        h in 1usize..100,
        grey in any::<bool>(),
        big in any::<bool>(),
        offset in -1e3f32..1e3,
    ) {
        let bytes = pfm_bytes(w, h, grey, big, offset);
        let channels = if grey { 1 } else { 3 };
        let expect = HdrImage::from_fn(w, h, |x, y| {
            let k = ((h - 1 - y) * w + x) * channels;
            let v = |c: usize| (k + if grey { 0 } else { c }) as f32 * 0.5 + offset;
            [v(0), v(1), v(2)]
        });
        let dir = temp_dir("pfm_files");
        let path = dir.join(format!("{w}x{h}-{grey}-{big}.pfm"));
        std::fs::write(&path, &bytes).unwrap();
        let read = io::read_image(&path, &ReadOptions::default()).unwrap().image;
        prop_assert!(read == expect, "from the file");
        prop_assert!(decode(&bytes).unwrap() == expect, "from memory");
        std::fs::write(&path, &bytes[..bytes.len() - 1]).unwrap();
        let cut = io::read_image(&path, &ReadOptions::default()).unwrap_err();
        prop_assert_eq!(cut.kind(), ErrorKind::Truncated);
        prop_assert!(cut.to_string().contains(&path.display().to_string()), "{}", cut);
        std::fs::remove_file(&path).unwrap();
    }
}

proptest! {
    #[test]
    fn pfm_round_trips_exactly(w in 1usize..20, h in 1usize..20, seed in 0u32..1000) {
        let img = HdrImage::from_fn(w, h, |x, y| [seed as f32 * 0.5 + x as f32, -(y as f32), 1e-30 * (x + 1) as f32]);
        let mut bytes = Vec::new();
        io::pfm::encode(&img, &mut bytes).unwrap();
        prop_assert_eq!(decode(&bytes).unwrap(), img);
    }

    #[test]
    fn hdr_decoder_never_panics_on_random_bytes(tail in proptest::collection::vec(any::<u8>(), 0..300), w in 1usize..40, h in 1usize..6) {
        let mut bytes = rgbe_header("", w, h);
        bytes.extend_from_slice(&tail);
        let _ = decode(&bytes);
    }

    #[test]
    fn rgbe_round_trip_is_within_one_step(r in 0.0f32..1e6, g in 0.0f32..1e6, b in 0.0f32..1e6) {
        let mut bytes = rgbe_header("", 1, 1);
        bytes.extend_from_slice(&io::hdr::to_rgbe([r, g, b]));
        let back = decode(&bytes).unwrap().get(0, 0);
        let m = r.max(g).max(b);
        for (a, x) in [r, g, b].iter().zip(back) {
            prop_assert!((a - x).abs() <= m / 128.0 + 1e-30, "{} vs {}", a, x);
        }
    }
}

#[test]
fn exr_reads_every_compression_and_tiling() {
    use exr::prelude::*;
    let dir = temp_dir("compressions");
    let (w, h) = (37, 21);
    let value = |x: usize, y: usize| (0.5 + x as f32 * 0.25, 1.0 + y as f32, 0.125 * (x + y) as f32);
    let compressions = [
        (Compression::Uncompressed, 0.0),
        (Compression::RLE, 0.0),
        (Compression::ZIP1, 0.0),
        (Compression::ZIP16, 0.0),
        (Compression::PIZ, 0.0),
        // PXR24 keeps 24 bits of a float; B44 and DWA are lossy.
        (Compression::PXR24, 1e-4),
        (Compression::B44, 0.2),
        (Compression::DWAB(None), 0.1),
    ];
    for (compression, tol) in compressions {
        for blocks in [Blocks::ScanLines, Blocks::Tiles(Vec2(16, 16))] {
            let path = dir.join(format!("{compression}-{}.exr", matches!(blocks, Blocks::Tiles(_))));
            let encoding = Encoding { compression, blocks, line_order: LineOrder::Increasing };
            // B44 compresses only half floats; write halves throughout.
            let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
                let (r, g, b) = value(p.x(), p.y());
                (f16::from_f32(b), f16::from_f32(g), f16::from_f32(r))
            });
            // Stored as B, G, R to check that channels are found by name, not position.
            let channels = SpecificChannels {
                channels: (
                    ChannelDescription::named("B", SampleType::F16),
                    ChannelDescription::named("G", SampleType::F16),
                    ChannelDescription::named("R", SampleType::F16),
                ),
                pixels: channels.pixels,
            };
            Image::from_layer(Layer::new((w, h), LayerAttributes::default(), encoding, channels))
                .write()
                .to_file(&path)
                .unwrap();
            let img = io::read_image(&path, &ReadOptions::default())
                .unwrap_or_else(|e| panic!("{compression}: {e}"))
                .image;
            for y in 0..h {
                for x in 0..w {
                    let (r, g, b) = value(x, y);
                    let p = img.get(x, y);
                    for (got, want) in p.iter().zip([r, g, b]) {
                        assert!(
                            (got - want).abs() <= tol * want.max(1.0) + 1e-3 * want,
                            "{compression} {blocks:?} ({x},{y}): {p:?} vs {:?}",
                            (r, g, b)
                        );
                    }
                }
            }
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// A valid file of each format, to mutate.
fn seeds() -> Vec<Vec<u8>> {
    let img = HdrImage::from_fn(9, 5, |x, y| [x as f32 * 0.3, y as f32, 2.0]);
    let mut hdr = Vec::new();
    io::hdr::encode(&img, &mut hdr).unwrap();
    let mut pfm = Vec::new();
    io::pfm::encode(&img, &mut pfm).unwrap();
    let dir = std::env::temp_dir().join(format!("relume-fuzz-seeds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut out = vec![hdr, pfm];
    for ext in ["exr", "png"] {
        let path = dir.join(format!("seed.{ext}"));
        io::write_image(&path, &img, &WriteOptions::default()).unwrap();
        out.push(std::fs::read(&path).unwrap());
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    // Bounded fuzzing in CI: random bytes, and valid files with random bytes overwritten or cut,
    // through the one entry point every reader shares. Errors are fine; panics are not.
    #[test]
    fn random_and_mutated_files_are_errors_or_images_never_panics(
        which in 0usize..4,
        random in proptest::collection::vec(any::<u8>(), 0..256),
        edits in proptest::collection::vec((any::<u16>(), any::<u8>()), 0..8),
        cut in any::<u16>(),
        raw in any::<bool>(),
    ) {
        let mut bytes = if raw { random } else { seeds().swap_remove(which) };
        if !bytes.is_empty() {
            for (at, value) in &edits {
                let i = *at as usize % bytes.len();
                bytes[i] = *value;
            }
            bytes.truncate(bytes.len() - (cut as usize % bytes.len()) / 2);
        }
        let options = ReadOptions { max_pixels: 1 << 16, ..ReadOptions::default() };
        if let Ok(loaded) = io::decode_image(&bytes, "fuzzed", &options) {
            prop_assert!(loaded.image.pixels().len() as u64 <= 1 << 16);
        }
    }
}
