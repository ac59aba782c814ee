//! OpenEXR through the `exr` crate: any compression it decodes, half or float, scanline or tiled.

use std::io::{BufReader, Cursor, Seek, Write};

use exr::prelude::*;

use crate::color::Chromaticities;
use crate::error::{Error, ErrorKind, Result};
use crate::image::HdrImage;
use crate::mapping::Mapping;

/// What an EXR header says beyond its pixels.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExrInfo {
    /// The `envmap` attribute: lat-long or cube.
    pub envmap: Option<Mapping>,
    /// The `chromaticities` attribute.
    pub chromaticities: Option<Chromaticities>,
}

fn exr_error(what: &str, e: exr::error::Error) -> Error {
    match e {
        exr::error::Error::NotSupported(m) => Error::not_supported(what, m.to_string()),
        exr::error::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::new(what, ErrorKind::Truncated, "truncated EXR")
        }
        exr::error::Error::Io(io) => Error::invalid(what, format!("EXR read failed: {io}")),
        // The exr crate reports a chunk table that points past the end of the data this way.
        exr::error::Error::Invalid(m) if m.contains("missing bytes") => {
            Error::new(what, ErrorKind::Truncated, format!("truncated EXR ({m})"))
        }
        exr::error::Error::Invalid(m) => Error::invalid(what, format!("corrupt EXR: {m}")),
        exr::error::Error::Aborted => Error::invalid(what, "EXR read aborted"),
    }
}

/// Decodes the first RGB (or luminance `Y`) layer of an EXR held in memory, at its largest
/// resolution level. The size is checked against `max_pixels` before any pixel is allocated.
pub fn decode(bytes: &[u8], what: &str, max_pixels: u64) -> Result<(HdrImage, ExrInfo)> {
    let meta =
        exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(|e| exr_error(what, e))?;
    let header = meta.headers.first().ok_or_else(|| Error::invalid(what, "EXR has no layers"))?;
    let size = header.layer_size;
    if (size.width() as u64).saturating_mul(size.height() as u64) > max_pixels {
        return Err(Error::too_large(what, size.width() as u64, size.height() as u64, max_pixels));
    }
    if header.deep {
        return Err(Error::not_supported(what, "deep EXR data"));
    }
    let names: Vec<String> = header.channels.list.iter().map(|c| c.name.to_string()).collect();
    let has = |n: &str| names.iter().any(|c| c == n);
    let reader = Cursor::new(bytes);
    let (image, info) = if has("R") && has("G") && has("B") {
        let img = read()
            .no_deep_data()
            .largest_resolution_level()
            .rgb_channels(
                |res, _| HdrImage::filled(res.width(), res.height(), [0.0; 3]),
                |img: &mut HdrImage, pos, (r, g, b): (f32, f32, f32)| img.set(pos.x(), pos.y(), [r, g, b]),
            )
            .first_valid_layer()
            .all_attributes()
            .from_buffered(reader)
            .map_err(|e| exr_error(what, e))?;
        let info = info_of(&img.attributes, &img.layer_data.attributes);
        (img.layer_data.channel_data.pixels, info)
    } else if has("Y") {
        let img = read()
            .no_deep_data()
            .largest_resolution_level()
            .specific_channels()
            .required("Y")
            .collect_pixels(
                |res, _| HdrImage::filled(res.width(), res.height(), [0.0; 3]),
                |img: &mut HdrImage, pos, (y,): (f32,)| img.set(pos.x(), pos.y(), [y; 3]),
            )
            .first_valid_layer()
            .all_attributes()
            .from_buffered(reader)
            .map_err(|e| exr_error(what, e))?;
        let info = info_of(&img.attributes, &img.layer_data.attributes);
        (img.layer_data.channel_data.pixels, info)
    } else {
        return Err(Error::not_supported(what, format!("EXR channels {names:?}: relume needs R, G, B or Y")));
    };
    Ok((image, info))
}

fn info_of(image: &ImageAttributes, layer: &LayerAttributes) -> ExrInfo {
    let envmap = layer.environment_map.map(|e| match e {
        exr::meta::attribute::EnvironmentMap::LatitudeLongitude => Mapping::LatLong,
        exr::meta::attribute::EnvironmentMap::Cube => Mapping::CubeStrip,
    });
    let chromaticities = image.chromaticities.map(|c| {
        let p = |v: Vec2<f32>| [v.x() as f64, v.y() as f64];
        Chromaticities { red: p(c.red), green: p(c.green), blue: p(c.blue), white: p(c.white) }
    });
    ExrInfo { envmap, chromaticities }
}

pub use super::PixelType;

/// Writes `image` as ZIP-compressed RGB scanlines, tagging lat-long and cube-strip maps with the
/// `envmap` attribute so that other tools know their layout.
pub fn encode(
    image: &HdrImage,
    mapping: Option<Mapping>,
    pixel_type: PixelType,
    out: impl Write + Seek,
) -> Result<(), String> {
    let attributes = LayerAttributes {
        environment_map: match mapping {
            Some(Mapping::LatLong) => Some(exr::meta::attribute::EnvironmentMap::LatitudeLongitude),
            Some(Mapping::CubeStrip) => Some(exr::meta::attribute::EnvironmentMap::Cube),
            _ => None,
        },
        software_name: Some(Text::from("relume")),
        ..LayerAttributes::default()
    };
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let size = (image.width(), image.height());
    let result = match pixel_type {
        PixelType::F32 => {
            let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
                let p = image.get(pos.x(), pos.y());
                (p[0], p[1], p[2])
            });
            Image::from_layer(Layer::new(size, attributes, encoding, channels)).write().to_buffered(out)
        }
        PixelType::F16 => {
            let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
                let p = image.get(pos.x(), pos.y());
                (f16::from_f32(p[0]), f16::from_f32(p[1]), f16::from_f32(p[2]))
            });
            Image::from_layer(Layer::new(size, attributes, encoding, channels)).write().to_buffered(out)
        }
    };
    result.map_err(|e| e.to_string())
}

/// Reads only the header of an EXR file: its size and attributes.
pub fn read_header(path: &std::path::Path) -> Result<((usize, usize), ExrInfo)> {
    let what = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, &e))?;
    let meta = exr::meta::MetaData::read_from_buffered(BufReader::new(file), false)
        .map_err(|e| exr_error(&what, e))?;
    let header = meta.headers.first().ok_or_else(|| Error::invalid(&what, "EXR has no layers"))?;
    Ok((
        (header.layer_size.width(), header.layer_size.height()),
        info_of(&header.shared_attributes, &header.own_attributes),
    ))
}
