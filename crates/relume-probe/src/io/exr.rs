//! OpenEXR through the `exr` crate: any compression it decodes, half or float, scanline or tiled.

use std::io::{BufReader, Cursor, Seek, Write};

use exr::prelude::*;

use crate::color::Chromaticities;
use crate::error::{Error, ErrorKind, Result};
use crate::image::HdrImage;
use crate::mapping::Mapping;
use crate::probe::LatLongConvention;
use exr::meta::attribute::IntegerBounds;

/// What an EXR header says beyond its pixels, and what reading it noticed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExrInfo {
    /// The `envmap` attribute: lat-long or cube.
    pub envmap: Option<Mapping>,
    /// The `chromaticities` attribute.
    pub chromaticities: Option<Chromaticities>,
    /// The lat-long convention relume wrote the map in, where not OpenEXR's.
    pub convention: Option<LatLongConvention>,
    /// The layer read, where the file has named layers or parts.
    pub layer: Option<String>,
    /// Facts worth showing: a data window padded or cropped, a layer chosen among several.
    pub warnings: Vec<String>,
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

/// Refuses a file whose data or display window holds more than `max_pixels`, from its
/// headers alone, before any pixel is allocated; returns the headers.
fn check_size(bytes: &[u8], what: &str, max_pixels: u64) -> Result<exr::meta::MetaData> {
    let meta =
        exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(|e| exr_error(what, e))?;
    let first = meta.headers.first().ok_or_else(|| Error::invalid(what, "EXR has no layers"))?;
    if meta.headers.iter().any(|h| h.deep) {
        return Err(Error::not_supported(what, "deep EXR data"));
    }
    let display = first.shared_attributes.display_window.size;
    for size in meta.headers.iter().map(|h| h.layer_size).chain([display]) {
        if (size.width() as u64).saturating_mul(size.height() as u64) > max_pixels {
            return Err(Error::too_large(what, size.width() as u64, size.height() as u64, max_pixels));
        }
    }
    Ok(meta)
}

/// Decodes one layer of an EXR held in memory, at its largest resolution level, placed in the
/// display window: `layer` names it (a part's name, or the prefix of Blender-style channels
/// `NAME.R`); without it, the first part with R, G, B (or Y), else the first named RGB layer.
/// Luminance-chroma (Y, RY, BY) becomes RGB. The size is checked against `max_pixels` before
/// any pixel is allocated.
pub fn decode(bytes: &[u8], what: &str, max_pixels: u64, layer: Option<&str>) -> Result<(HdrImage, ExrInfo)> {
    let meta = check_size(bytes, what, max_pixels)?;
    if layer.is_none() && is_plain_rgb(&meta) {
        return decode_plain_rgb(bytes, what);
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| exr_error(what, e))?;
    let (index, prefix) = choose_layer(&image, layer, what)?;
    let chosen = &image.layer_data[index];
    let mut info = info_of(&image.attributes, &chosen.attributes);
    let names = layer_names(&image);
    info.layer = prefix.clone().or_else(|| chosen.attributes.layer_name.as_ref().map(|n| n.to_string()));
    if layer.is_none() && names.len() > 1 {
        let read = info.layer.clone().unwrap_or_else(|| "the unnamed one".into());
        info.warnings.push(format!("the file has layers {names:?}; read {read}"));
    }
    let data = layer_pixels(chosen, prefix.as_deref(), info.chromaticities, what)?;
    let origin = chosen.attributes.layer_position;
    let placed = place_in_display_window(data, origin, &image.attributes.display_window, &mut info.warnings)?;
    Ok((placed, info))
}

/// Whether the file is one part whose channels are R, G, B and perhaps A, all half or all
/// float: the layer to read is then that part, and its pixels can go straight into place.
fn is_plain_rgb(meta: &exr::meta::MetaData) -> bool {
    let [header] = meta.headers.as_slice() else { return false };
    let channels = &header.channels.list;
    let names: Vec<String> = channels.iter().map(|c| c.name.to_string()).collect();
    let has_rgb = ["R", "G", "B"].iter().all(|n| names.iter().any(|m| m == n));
    let nothing_else = names.iter().all(|n| ["R", "G", "B", "A"].contains(&n.as_str()));
    let one_type = channels.iter().all(|c| c.sample_type == channels[0].sample_type)
        && matches!(channels[0].sample_type, SampleType::F16 | SampleType::F32);
    has_rgb && nothing_else && one_type
}

/// A plain RGB file ([`is_plain_rgb`]) read into interleaved pixels as its blocks are
/// decompressed, without the planar copy of every channel that the general path makes.
fn decode_plain_rgb(bytes: &[u8], what: &str) -> Result<(HdrImage, ExrInfo)> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size, _| (size.width(), vec![[0f32; 3]; size.width() * size.height()]),
            |(width, pixels): &mut (usize, Vec<[f32; 3]>), at, (r, g, b): (f32, f32, f32)| {
                pixels[at.y() * *width + at.x()] = [r, g, b]
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| exr_error(what, e))?;
    let (attributes, layer) = (image.attributes, image.layer_data);
    let mut info = info_of(&attributes, &layer.attributes);
    info.layer = layer.attributes.layer_name.as_ref().map(|n| n.to_string());
    let (w, h) = (layer.size.width(), layer.size.height());
    let data = HdrImage::new(w, h, layer.channel_data.pixels.1).map_err(|e| e.about(what))?;
    let origin = layer.attributes.layer_position;
    let placed = place_in_display_window(data, origin, &attributes.display_window, &mut info.warnings)?;
    Ok((placed, info))
}

type AnyImage = Image<Layers<AnyChannels<FlatSamples>>>;
type AnyLayer = Layer<AnyChannels<FlatSamples>>;

/// Every layer a user could name: part names and channel-name prefixes with R, G and B.
fn layer_names(image: &AnyImage) -> Vec<String> {
    let mut names = Vec::new();
    for layer in &image.layer_data {
        if let Some(n) = &layer.attributes.layer_name {
            names.push(n.to_string());
        }
        for c in &layer.channel_data.list {
            let name = c.name.to_string();
            if let Some(prefix) = name.strip_suffix(".R")
                && has_rgb(layer, Some(prefix))
                && !names.iter().any(|n| n == prefix)
            {
                names.push(prefix.to_string());
            }
        }
    }
    names
}

/// Whether `layer` holds `PREFIX.R`, `.G`, `.B` (or plain `R`, `G`, `B` without a prefix).
fn has_rgb(layer: &AnyLayer, prefix: Option<&str>) -> bool {
    ["R", "G", "B"].iter().all(|c| channel(layer, prefix, c).is_some())
}

/// The channel `PREFIX.NAME`, or `NAME` without a prefix.
fn channel<'a>(layer: &'a AnyLayer, prefix: Option<&str>, name: &str) -> Option<&'a AnyChannel<FlatSamples>> {
    let full = match prefix {
        Some(p) => format!("{p}.{name}"),
        None => name.to_string(),
    };
    layer.channel_data.list.iter().find(|c| c.name.to_string() == full)
}

/// The layer to read (its index) and the channel prefix within it, if any.
fn choose_layer(image: &AnyImage, asked: Option<&str>, what: &str) -> Result<(usize, Option<String>)> {
    let layers = &image.layer_data;
    if let Some(name) = asked {
        for (i, l) in layers.iter().enumerate() {
            if l.attributes.layer_name.as_ref().is_some_and(|n| n == name) {
                return Ok((i, None));
            }
            if has_rgb(l, Some(name)) {
                return Ok((i, Some(name.to_string())));
            }
        }
        let names = layer_names(image);
        let has = if names.is_empty() { "only unnamed channels".to_string() } else { format!("{names:?}") };
        return Err(Error::invalid(what, format!("no layer named {name:?} (the file has {has})")));
    }
    if let Some(i) = layers.iter().position(|l| has_rgb(l, None) || channel(l, None, "Y").is_some()) {
        return Ok((i, None));
    }
    if let Some(first) = layer_names(image).into_iter().find(|n| layers.iter().any(|l| has_rgb(l, Some(n)))) {
        let i = layers.iter().position(|l| has_rgb(l, Some(&first))).unwrap_or(0);
        return Ok((i, Some(first)));
    }
    let names: Vec<String> =
        layers.iter().flat_map(|l| l.channel_data.list.iter().map(|c| c.name.to_string())).collect();
    Err(Error::not_supported(what, format!("EXR channels {names:?}: relume needs R, G, B or Y")))
}

/// The layer's RGB at its data window's size: R, G, B, or luminance-chroma Y, RY, BY, or Y.
fn layer_pixels(
    layer: &AnyLayer,
    prefix: Option<&str>,
    chroma: Option<Chromaticities>,
    what: &str,
) -> Result<HdrImage> {
    let (w, h) = (layer.size.width(), layer.size.height());
    let get = |name: &str| channel(layer, prefix, name).map(|c| &c.sample_data);
    let at = |s: &FlatSamples, i: usize| s.value_by_flat_index(i).to_f32();
    let pixels: Vec<[f32; 3]> = if let (Some(r), Some(g), Some(b)) = (get("R"), get("G"), get("B")) {
        interleave([r, g, b])
    } else if let Some(y) = get("Y") {
        match (get("RY"), get("BY")) {
            (Some(ry), Some(by)) => {
                let weights = luma_weights(chroma);
                (0..w * h).map(|i| from_yca(at(y, i), at(ry, i), at(by, i), weights)).collect()
            }
            _ => (0..w * h).map(|i| [at(y, i); 3]).collect(),
        }
    } else {
        return Err(Error::not_supported(what, "the layer has no R, G, B or Y channels"));
    };
    HdrImage::new(w, h, pixels).map_err(|e| e.about(what))
}

/// Three planar channels as RGB pixels. Float and half channels are read as slices in
/// parallel: per-sample dispatch on the sample type cost as much as the decompression.
fn interleave(channels: [&FlatSamples; 3]) -> Vec<[f32; 3]> {
    use crate::par::prelude::*;
    match channels {
        [FlatSamples::F32(r), FlatSamples::F32(g), FlatSamples::F32(b)] => {
            r.par_iter().zip(g.par_iter()).zip(b.par_iter()).map(|((r, g), b)| [*r, *g, *b]).collect()
        }
        [FlatSamples::F16(r), FlatSamples::F16(g), FlatSamples::F16(b)] => r
            .par_iter()
            .zip(g.par_iter())
            .zip(b.par_iter())
            .map(|((r, g), b)| [r.to_f32(), g.to_f32(), b.to_f32()])
            .collect(),
        [r, g, b] => {
            let at = |s: &FlatSamples, i: usize| s.value_by_flat_index(i).to_f32();
            (0..r.len()).map(|i| [at(r, i), at(g, i), at(b, i)]).collect()
        }
    }
}

/// The luminance weights of RGB under `chroma` (Rec.709 without): Y's row of RGB → XYZ.
fn luma_weights(chroma: Option<Chromaticities>) -> [f32; 3] {
    let m =
        chroma.unwrap_or(Chromaticities::REC709).rgb_to_xyz().or_else(|| Chromaticities::REC709.rgb_to_xyz());
    m.map_or([0.2126, 0.7152, 0.0722], |m| [m.x_axis.y as f32, m.y_axis.y as f32, m.z_axis.y as f32])
}

/// OpenEXR's luminance-chroma to RGB: R = (1 + RY)·Y, B = (1 + BY)·Y, and G from Y = w·RGB.
fn from_yca(y: f32, ry: f32, by: f32, w: [f32; 3]) -> [f32; 3] {
    let (r, b) = ((1.0 + ry) * y, (1.0 + by) * y);
    [r, (y - w[0] * r - w[2] * b) / w[1], b]
}

/// The data window's pixels placed in the display window: parts outside it cropped, parts of
/// it without data black, each said in a warning.
fn place_in_display_window(
    data: HdrImage,
    origin: Vec2<i32>,
    display: &IntegerBounds,
    warnings: &mut Vec<String>,
) -> Result<HdrImage> {
    let (dx, dy) = (origin.x() - display.position.x(), origin.y() - display.position.y());
    let (dw, dh) = (display.size.width(), display.size.height());
    if (dx, dy, data.width(), data.height()) == (0, 0, dw, dh) {
        return Ok(data);
    }
    let mut out = HdrImage::filled(dw, dh, [0.0; 3]);
    let mut inside = 0usize;
    for y in 0..data.height() {
        for x in 0..data.width() {
            let (ox, oy) = (x as i64 + dx as i64, y as i64 + dy as i64);
            if ox >= 0 && oy >= 0 && (ox as usize) < dw && (oy as usize) < dh {
                out.set(ox as usize, oy as usize, data.get(x, y));
                inside += 1;
            }
        }
    }
    let outside = data.width() * data.height() - inside;
    if outside > 0 {
        warnings.push(format!(
            "{outside} pixels of the data window lie outside the display window and were dropped"
        ));
    }
    let missing = dw * dh - inside;
    if missing > 0 {
        let share = 100.0 * missing as f64 / (dw * dh) as f64;
        warnings.push(format!(
            "the data window covers only part of the display window: {missing} pixels ({share:.1}%) have no data and read as black"
        ));
    }
    Ok(out)
}

/// The attribute that names the mappings OpenEXR's `envmap` has no value for (a mirror ball,
/// an angular map, a cube cross or row), so that relume's own files read back as written.
const MAPPING_ATTRIBUTE: &str = "relumeMapping";

/// The attribute that names a map's convention where it is not OpenEXR's (the `envmap`
/// attribute's), so that a map written in Blender's reads back in Blender's.
const CONVENTION_ATTRIBUTE: &str = "relumeConvention";

fn info_of(image: &ImageAttributes, layer: &LayerAttributes) -> ExrInfo {
    let named = || match layer.other.get(&Text::from(MAPPING_ATTRIBUTE)) {
        Some(AttributeValue::Text(t)) => Mapping::from_name(&t.to_string()),
        _ => None,
    };
    let envmap = layer
        .environment_map
        .map(|e| match e {
            exr::meta::attribute::EnvironmentMap::LatitudeLongitude => Mapping::LatLong,
            exr::meta::attribute::EnvironmentMap::Cube => Mapping::CubeStrip,
        })
        .or_else(named);
    let chromaticities = image.chromaticities.map(|c| {
        let p = |v: Vec2<f32>| [v.x() as f64, v.y() as f64];
        Chromaticities { red: p(c.red), green: p(c.green), blue: p(c.blue), white: p(c.white) }
    });
    let convention = match layer.other.get(&Text::from(CONVENTION_ATTRIBUTE)) {
        Some(AttributeValue::Text(t)) => LatLongConvention::from_name(&t.to_string()),
        _ => None,
    };
    ExrInfo { envmap, chromaticities, convention, ..ExrInfo::default() }
}

pub use super::PixelType;

/// Writes `image` as ZIP-compressed RGB scanlines, tagging lat-long and cube-strip maps with the
/// `envmap` attribute so that other tools know their layout, and other mappings with
/// `relumeMapping`. The header is the one exr's own
/// writer infers, so the file is the same byte for byte; the blocks are laid out here, in
/// parallel, since exr's writer lays out every block on the calling thread, and that alone
/// kept a half-float write from gaining anything from a second thread.
pub fn encode(
    image: &HdrImage,
    (mapping, convention): (Option<Mapping>, LatLongConvention),
    pixel_type: PixelType,
    out: impl Write + Seek,
) -> Result<(), String> {
    let environment_map = match mapping {
        Some(Mapping::LatLong) => Some(exr::meta::attribute::EnvironmentMap::LatitudeLongitude),
        Some(Mapping::CubeStrip) => Some(exr::meta::attribute::EnvironmentMap::Cube),
        _ => None,
    };
    let mut attributes = LayerAttributes {
        environment_map,
        software_name: Some(Text::from("relume")),
        ..LayerAttributes::default()
    };
    if let Some(m) = mapping.filter(|_| environment_map.is_none()) {
        attributes.other.insert(Text::from(MAPPING_ATTRIBUTE), AttributeValue::Text(Text::from(m.name())));
    }
    // The convention turns the whole map, whatever its layout, as reading it turns it back.
    if mapping.is_some() && convention != LatLongConvention::OpenExr {
        let name = AttributeValue::Text(Text::from(convention.name()));
        attributes.other.insert(Text::from(CONVENTION_ATTRIBUTE), name);
    }
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let size = (image.width(), image.height());
    let headers = match pixel_type {
        PixelType::F32 => {
            let channels = SpecificChannels::rgb(|_: Vec2<usize>| (0.0f32, 0.0f32, 0.0f32));
            Image::from_layer(Layer::new(size, attributes, encoding, channels)).write().infer_meta_data()
        }
        PixelType::F16 => {
            let channels = SpecificChannels::rgb(|_: Vec2<usize>| (f16::ZERO, f16::ZERO, f16::ZERO));
            Image::from_layer(Layer::new(size, attributes, encoding, channels)).write().infer_meta_data()
        }
    };
    exr::block::write(out, headers, true, |meta, chunks| write_blocks(image, pixel_type, &meta, chunks))
        .map_err(|e| e.to_string())
}

/// About this many pixels of blocks are laid out and compressed at once: enough to keep every
/// thread busy, few enough that a group's compressed chunks stay small beside the image.
const GROUP_PIXELS: usize = 1 << 20;

/// Lays out and compresses the blocks a group at a time, in parallel, and writes each group's
/// chunks in order.
fn write_blocks(
    image: &HdrImage,
    pixel_type: PixelType,
    meta: &exr::meta::MetaData,
    chunks: &mut impl exr::block::writer::ChunksWriter,
) -> exr::error::UnitResult {
    use crate::par::prelude::*;
    let header = &meta.headers[0];
    // The header lists the channels by name, B before G before R.
    let order: Vec<usize> = header
        .channels
        .list
        .iter()
        .map(|c| ["R", "G", "B"].iter().position(|n| c.name == **n))
        .collect::<Option<_>>()
        .ok_or_else(|| exr::error::Error::Invalid("channels other than R, G, B".into()))?;
    let blocks: Vec<(usize, exr::block::BlockIndex)> =
        meta.enumerate_ordered_header_block_indices().collect();
    let per_block = header.max_block_pixel_size().area().max(1);
    for group in blocks.chunks((GROUP_PIXELS / per_block).max(1)) {
        let compressed: Vec<exr::error::Result<exr::block::chunk::Chunk>> = group
            .par_iter()
            .map(|(_, index)| {
                let data = block_bytes(image, index, pixel_type, &order);
                exr::block::UncompressedBlock { index: *index, data }.compress_to_chunk(&meta.headers)
            })
            .collect();
        for ((i, _), chunk) in group.iter().zip(compressed) {
            chunks.write_chunk(*i, chunk?)?;
        }
    }
    Ok(())
}

/// A block's samples as exr lays them out: line by line, each line's channels one after
/// another in the header's `order`, native-endian.
fn block_bytes(
    image: &HdrImage,
    index: &exr::block::BlockIndex,
    pixel_type: PixelType,
    order: &[usize],
) -> Vec<u8> {
    let (x0, y0) = (index.pixel_position.x(), index.pixel_position.y());
    let (w, h) = (index.pixel_size.width(), index.pixel_size.height());
    let bytes = match pixel_type {
        PixelType::F32 => 4,
        PixelType::F16 => 2,
    };
    let mut data = Vec::with_capacity(w * h * order.len() * bytes);
    for y in y0..y0 + h {
        let row = &image.pixels()[y * image.width() + x0..][..w];
        for &c in order {
            match pixel_type {
                PixelType::F32 => data.extend(row.iter().flat_map(|p| p[c].to_ne_bytes())),
                PixelType::F16 => data.extend(row.iter().flat_map(|p| f16::from_f32(p[c]).to_ne_bytes())),
            }
        }
    }
    data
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

/// The width and height of an EXR's larger window (data or display), from its headers.
pub fn size(path: &std::path::Path, what: &str) -> Result<(u64, u64)> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, &e))?;
    size_in(BufReader::new(file), what)
}

/// The size [`size`] gives, of an EXR read from `reader`.
pub fn size_in(reader: impl std::io::BufRead + Seek, what: &str) -> Result<(u64, u64)> {
    let meta = exr::meta::MetaData::read_from_buffered(reader, false).map_err(|e| exr_error(what, e))?;
    let first = meta.headers.first().ok_or_else(|| Error::invalid(what, "EXR has no layers"))?;
    let display = first.shared_attributes.display_window.size;
    let sizes = meta.headers.iter().map(|h| h.layer_size).chain([display]);
    let largest = sizes.max_by_key(|s| s.width() as u64 * s.height() as u64).unwrap_or(display);
    Ok((largest.width() as u64, largest.height() as u64))
}
