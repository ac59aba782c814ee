//! Command-line arguments.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use relume_probe::Mapping;

/// relume: turn a photographed object into a relightable asset.
#[derive(Parser, Debug)]
#[command(name = "relume", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Top-level commands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Inspect and convert light probes.
    #[command(subcommand)]
    Probe(ProbeCommand),
    /// Diffuse irradiance E/π of a probe, by any method, with its measured error.
    Prefilter(PrefilterArgs),
    /// Rasterise a mesh in UV space: per-texel position, normal, coverage, triangle.
    Raster(RasterArgs),
    /// Solve for the diffuse map: albedo from a captured radiance texture and a probe.
    Delight(Box<DelightArgs>),
    /// Relight a diffuse map in texture space under a new probe.
    Relight(Box<RelightArgs>),
    /// Render camera views of the mesh, relit or with its raw texture.
    Render(Box<RenderArgs>),
    /// Run the pipeline on generated inputs; needs no files.
    Demo(DemoArgs),
}

/// `relume probe ...`
#[derive(Subcommand, Debug)]
pub enum ProbeCommand {
    /// Report a probe's format, mapping, radiance statistics and power.
    Info(InfoArgs),
    /// Resample a probe into another mapping or size.
    Convert(ConvertArgs),
}

/// Mapping names on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MappingArg {
    /// Equirectangular (OpenEXR convention unless --convention says otherwise).
    Latlong,
    /// Mirror ball (the paper's sphere map), orthographic camera on +Z.
    Mirrorball,
    /// Debevec's angular map.
    Angular,
    /// OpenEXR's 1:6 strip, +X −X +Y −Y +Z −Z, top to bottom.
    CubeStrip,
    /// 4:3 horizontal cross, OpenGL face orientation.
    CubeCrossH,
    /// 3:4 vertical cross, OpenGL face orientation.
    CubeCrossV,
    /// Six files; the path holds `{face}`, replaced by px nx py ny pz nz.
    CubeFaces,
    /// 6:1 row, +X −X +Y −Y +Z −Z left to right, OpenGL face orientation.
    CubeRow,
}

impl From<MappingArg> for Mapping {
    fn from(m: MappingArg) -> Mapping {
        match m {
            MappingArg::Latlong => Mapping::LatLong,
            MappingArg::Mirrorball => Mapping::MirrorBall,
            MappingArg::Angular => Mapping::Angular,
            MappingArg::CubeStrip => Mapping::CubeStrip,
            MappingArg::CubeCrossH => Mapping::CubeCrossH,
            MappingArg::CubeCrossV => Mapping::CubeCrossV,
            MappingArg::CubeFaces => Mapping::CubeFaces,
            MappingArg::CubeRow => Mapping::CubeRow,
        }
    }
}

/// Lat-long orientation presets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum ConventionArg {
    /// OpenEXR/Mitsuba: centre +Z, u = 0.25 toward +X.
    #[default]
    Openexr,
    /// Blender (Z-up), centre toward +X.
    Blender,
    /// three.js (Y-up), centre toward +X.
    Threejs,
}

impl From<ConventionArg> for relume_probe::LatLongConvention {
    fn from(c: ConventionArg) -> Self {
        match c {
            ConventionArg::Openexr => relume_probe::LatLongConvention::OpenExr,
            ConventionArg::Blender => relume_probe::LatLongConvention::Blender,
            ConventionArg::Threejs => relume_probe::LatLongConvention::ThreeJs,
        }
    }
}

/// What to do with non-Rec.709 EXR primaries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum ChromaticitiesArg {
    /// Keep the stored RGB (Blender's behaviour).
    #[default]
    Keep,
    /// Convert to linear Rec.709 / D65 with Bradford adaptation.
    Convert,
}

/// Preview tone curves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum TonemapArg {
    /// Narkowicz's ACES fit.
    #[default]
    Aces,
    /// x / (1 + x).
    Reinhard,
    /// Clip at 1 (`none` is the same: no curve, values above 1 clip).
    #[value(alias = "none")]
    Clamp,
}

impl From<TonemapArg> for relume_probe::color::Tonemap {
    fn from(t: TonemapArg) -> Self {
        match t {
            TonemapArg::Aces => relume_probe::color::Tonemap::Aces,
            TonemapArg::Reinhard => relume_probe::color::Tonemap::Reinhard,
            TonemapArg::Clamp => relume_probe::color::Tonemap::Clamp,
        }
    }
}

/// EXR sample types.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum PixelTypeArg {
    /// 32-bit float.
    #[default]
    Float,
    /// 16-bit half.
    Half,
}

/// How a probe file is read and placed in the world.
#[derive(Args, Debug, Clone)]
pub struct ProbeInput {
    /// The input mapping; detected from EXR metadata or the aspect ratio when absent.
    #[arg(long = "mapping", alias = "from", value_enum)]
    pub mapping: Option<MappingArg>,
    /// Lat-long orientation preset of the input.
    #[arg(long, value_enum, default_value_t)]
    pub convention: ConventionArg,
    /// Rotate the probe about +Y by this many degrees (right-hand rule: 90 takes +Z to +X).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub yaw: f32,
    /// Rotate the probe further by Euler angles X,Y,Z in degrees (about world X, then Y, then Z).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub probe_rotate: Option<String>,
    /// Multiply the probe's radiance by S, to bring it to the texture's units.
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub probe_scale: f32,
    /// Cut the ball out of a larger photo first: X,Y,W,H in pixels.
    #[arg(long, value_name = "X,Y,W,H")]
    pub ball_crop: Option<String>,
    /// Set NaN, Inf and negative pixels to 0 instead of failing.
    #[arg(long)]
    pub sanitize: bool,
    /// Refuse images with more pixels than this, before allocating them.
    #[arg(long, default_value_t = relume_probe::io::DEFAULT_MAX_PIXELS)]
    pub max_pixels: u64,
    /// EXR chromaticities: keep the stored RGB or convert to Rec.709.
    #[arg(long, value_enum, default_value_t)]
    pub chromaticities: ChromaticitiesArg,
}

/// `relume probe info`
#[derive(Args, Debug)]
pub struct InfoArgs {
    /// The probe file (for cube-faces, a path holding `{face}`).
    pub file: PathBuf,
    /// How to read it.
    #[command(flatten)]
    pub input: ProbeInput,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `relume probe convert`
#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// The input probe.
    pub input_file: PathBuf,
    /// How to read it.
    #[command(flatten)]
    pub input: ProbeInput,
    /// The output file: .exr, .hdr, .pfm, or .png for a tone-mapped preview.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// The output mapping.
    #[arg(long, value_enum)]
    pub to: MappingArg,
    /// Output size: N (lat-long width, ball side, or cube face) or WxH.
    #[arg(long)]
    pub size: Option<String>,
    /// Lat-long orientation preset of the output.
    #[arg(long, value_enum, default_value_t)]
    pub to_convention: ConventionArg,
    /// EXR sample type of the output.
    #[arg(long, value_enum, default_value_t)]
    pub pixel_type: PixelTypeArg,
    /// Preview exposure in stops (PNG output only).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub exposure: f32,
    /// Preview tone curve (PNG output only).
    #[arg(long, value_enum, default_value_t)]
    pub tonemap: TonemapArg,
}

/// `relume demo`
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Where to write the demo's outputs.
    #[arg(short = 'o', long = "output", default_value = "relume-demo")]
    pub output: PathBuf,
}

/// Prefiltering methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Quadrature over every pixel with its exact solid angle (the reference).
    Exact,
    /// Spherical harmonics with Ramamoorthi–Hanrahan's convolution.
    Sh,
    /// Monte Carlo, stratified and deterministic.
    Mc,
    /// Bright compact sources integrated exactly, the rest in SH (or coarse exact).
    Hybrid,
    /// Exact quadrature at --level tabulated on a cube map of --face texels, read bilinearly.
    Table,
    /// The cheapest method that meets --tolerance on this probe.
    Auto,
}

/// SH windows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum WindowArg {
    /// No taper.
    #[default]
    None,
    /// (1 + cos(π l/(L+1)))/2.
    Hann,
    /// sinc(l/(L+1)).
    Lanczos,
    /// exp(−2 (l/(L+1))²).
    Gauss,
}

/// Monte Carlo direction sampling.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum SamplingArg {
    /// Cosine-weighted.
    #[default]
    Cosine,
    /// Cosine and luminance, combined by multiple importance sampling.
    Mis,
}

/// Monte Carlo radiance lookups.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum LookupArg {
    /// Bilinear at full resolution.
    #[default]
    Point,
    /// From a pyramid level matched to each sample's footprint.
    Filtered,
}

/// How the hybrid method integrates the remainder.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum RemainderArg {
    /// SH of --order.
    #[default]
    Sh,
    /// Exact quadrature at --level.
    Exact,
}

/// How irradiance is computed: a method and its parameters, or `auto` and a tolerance.
#[derive(Args, Debug, Clone)]
pub struct MethodArgs {
    /// The method.
    #[arg(long, value_enum, default_value_t = MethodArg::Auto)]
    pub method: MethodArg,
    /// SH order (sh; the remainder of hybrid; the --sh-json output).
    #[arg(long, default_value_t = 2)]
    pub order: usize,
    /// SH window against ringing.
    #[arg(long, value_enum, default_value_t)]
    pub window: WindowArg,
    /// Monte Carlo samples per normal.
    #[arg(long, default_value_t = 256)]
    pub samples: usize,
    /// Monte Carlo direction sampling.
    #[arg(long, value_enum, default_value_t)]
    pub sampling: SamplingArg,
    /// Monte Carlo radiance lookups.
    #[arg(long, value_enum, default_value_t)]
    pub lookup: LookupArg,
    /// Exact quadrature after averaging the probe down by 2^K (exact; hybrid's exact remainder).
    #[arg(long, default_value_t = 0)]
    pub level: u32,
    /// Hybrid: how the remainder is integrated.
    #[arg(long, value_enum, default_value_t)]
    pub remainder: RemainderArg,
    /// Hybrid: at most this many sources.
    #[arg(long, default_value_t = 4)]
    pub sources: usize,
    /// Hybrid: a source pixel is at least this many times the mean luminance.
    #[arg(long, default_value_t = 20.0)]
    pub threshold: f32,
    /// Table: texels along each cube face.
    #[arg(long, default_value_t = relume_prefilter::auto::TABLE_FACE)]
    pub face: usize,
    /// Maximum relative error for auto, and the bar the report holds every method to.
    #[arg(long, default_value_t = 0.01)]
    pub tolerance: f64,
}

/// `relume prefilter`
#[derive(Args, Debug)]
pub struct PrefilterArgs {
    /// The probe file.
    pub probe: PathBuf,
    /// How to read it.
    #[command(flatten)]
    pub input: ProbeInput,
    /// How to compute irradiance.
    #[command(flatten)]
    pub method: MethodArgs,
    /// Irradiance map (E/π): .exr, .hdr, .pfm, or .png for a preview.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Mapping of the irradiance map.
    #[arg(long, value_enum, default_value_t = MappingArg::Latlong)]
    pub to: MappingArg,
    /// Size of the irradiance map: N or WxH (default 128x64 for lat-long).
    #[arg(long)]
    pub size: Option<String>,
    /// Write the radiance SH coefficients of --order as JSON.
    #[arg(long)]
    pub sh_json: Option<PathBuf>,
    /// Write a JSON report: method, parameters, timings, estimated error, negativity.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Normal sources.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum NormalsArg {
    /// The file's normals if it has them, else smooth.
    #[default]
    Auto,
    /// The file's normals (an error if it has none).
    File,
    /// Angle-weighted vertex normals, welded across UV seams.
    Smooth,
    /// Each triangle's own normal.
    Flat,
}

/// How a mesh is read.
#[derive(Args, Debug, Clone)]
pub struct MeshInput {
    /// Normal source.
    #[arg(long, value_enum, default_value_t)]
    pub normals: NormalsArg,
    /// glTF: use TEXCOORD_N.
    #[arg(long, default_value_t = 0)]
    pub uv_set: u32,
    /// OBJ: only this object or group.
    #[arg(long)]
    pub object: Option<String>,
    /// Wrap UVs outside [0, 1] instead of failing.
    #[arg(long)]
    pub uv_wrap: bool,
    /// Refuse meshes with more triangles than this.
    #[arg(long, default_value_t = 50_000_000)]
    pub max_triangles: usize,
}

/// `relume raster`
#[derive(Args, Debug)]
pub struct RasterArgs {
    /// The mesh: .obj, .gltf or .glb.
    pub mesh: PathBuf,
    /// How to read it.
    #[command(flatten)]
    pub input: MeshInput,
    /// Texture size: N or WxH.
    #[arg(long)]
    pub size: String,
    /// Gutter width in texels.
    #[arg(long, default_value_t = 8)]
    pub gutter: usize,
    /// Output folder.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// `relume delight`
#[derive(Args, Debug)]
pub struct DelightArgs {
    /// The mesh, with UVs: .obj, .gltf or .glb.
    #[arg(long)]
    pub mesh: PathBuf,
    /// How to read the mesh.
    #[command(flatten)]
    pub mesh_input: MeshInput,
    /// The captured radiance texture: .exr, .hdr or .pfm (linear), or .png or .jpg (sRGB).
    #[arg(long)]
    pub radiance: PathBuf,
    /// Emitted radiance Le to subtract, the texture's size and units.
    #[arg(long)]
    pub emission: Option<PathBuf>,
    /// Texture exposure in stops relative to the probe: L = texture · S · 2^EV.
    #[arg(long, value_name = "EV", default_value_t = 0.0, allow_hyphen_values = true)]
    pub exposure: f32,
    /// Texture scale relative to the probe: L = texture · S · 2^EV.
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub scale: f32,
    /// The probe of the object's surroundings.
    #[arg(long)]
    pub probe: PathBuf,
    /// How to read the probe (--sanitize and --max-pixels apply to the textures too).
    #[command(flatten)]
    pub probe_input: ProbeInput,
    /// How to compute irradiance.
    #[command(flatten)]
    pub method: MethodArgs,
    /// Texels with E below this fraction of the largest E over the mesh are invalid.
    #[arg(long, value_name = "F", default_value_t = relume_albedo::DEFAULT_FLOOR)]
    pub irradiance_floor: f32,
    /// Leave invalid texels black instead of filling them from their neighbours.
    #[arg(long)]
    pub no_fill: bool,
    /// Clamp albedo above 1 (it is always counted and reported).
    #[arg(long)]
    pub clamp: bool,
    /// Known albedo of the material under --reference-mask (a grey card: 0.18).
    #[arg(long, value_name = "VALUE", requires = "reference_mask")]
    pub reference_albedo: Option<f32>,
    /// Texels of the reference material: an image the texture's size, white where it is.
    #[arg(long, value_name = "MASK", requires = "reference_albedo")]
    pub reference_mask: Option<PathBuf>,
    /// Gutter grown around the UV islands after the solve, in texels.
    #[arg(long, default_value_t = 8)]
    pub gutter: usize,
    /// The albedo: .exr, .hdr or .pfm, linear; or .png (sRGB).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// EXR sample type of the albedo and confidence maps. Half's steps (at most 0.05% of the
    /// value) are far finer than the solve's accuracy, and it writes twice as fast as float.
    #[arg(long, value_enum, default_value = "half")]
    pub pixel_type: PixelTypeArg,
    /// Also write an sRGB PNG of the albedo.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Also write the per-texel confidence in [0, 1].
    #[arg(long)]
    pub confidence: Option<PathBuf>,
    /// Write a JSON report: method, error estimate, texel counts, albedo statistics, timings.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// `relume relight`
#[derive(Args, Debug)]
pub struct RelightArgs {
    /// The mesh, with UVs: .obj, .gltf or .glb.
    #[arg(long)]
    pub mesh: PathBuf,
    /// How to read the mesh.
    #[command(flatten)]
    pub mesh_input: MeshInput,
    /// The diffuse map (albedo), as `relume delight` writes it.
    #[arg(long)]
    pub albedo: PathBuf,
    /// Emitted radiance Le to add, the albedo's size.
    #[arg(long)]
    pub emission: Option<PathBuf>,
    /// The new probe.
    #[arg(long)]
    pub probe: PathBuf,
    /// How to read the probe.
    #[command(flatten)]
    pub probe_input: ProbeInput,
    /// How to compute irradiance.
    #[command(flatten)]
    pub method: MethodArgs,
    /// Gutter grown around the UV islands, in texels.
    #[arg(long, default_value_t = 8)]
    pub gutter: usize,
    /// The relit radiance texture: .exr, .hdr or .pfm (linear).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Also write a tone-mapped sRGB PNG preview.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Preview exposure in stops.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub exposure: f32,
    /// Preview tone curve.
    #[arg(long, value_enum, default_value_t)]
    pub tonemap: TonemapArg,
    /// Write a JSON report: method, error estimate, timings.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// `relume render`
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The mesh, with UVs: .obj, .gltf or .glb.
    #[arg(long)]
    pub mesh: PathBuf,
    /// How to read the mesh.
    #[command(flatten)]
    pub mesh_input: MeshInput,
    /// The diffuse map, relit under --probe.
    #[arg(long, required_unless_present = "texture")]
    pub albedo: Option<PathBuf>,
    /// A texture shown as it is, its lighting baked in (the paper's fig. 3(a)).
    #[arg(long)]
    pub texture: Option<PathBuf>,
    /// Write the raw texture and the relit diffuse map side by side (needs both).
    #[arg(long, requires_all = ["albedo", "texture"])]
    pub compare: bool,
    /// The probe that lights the view and forms its background.
    #[arg(long)]
    pub probe: PathBuf,
    /// How to read the probe.
    #[command(flatten)]
    pub probe_input: ProbeInput,
    /// How to compute irradiance.
    #[command(flatten)]
    pub method: MethodArgs,
    /// Camera position X,Y,Z; without it the camera frames the mesh's bounding box.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub eye: Option<String>,
    /// The point the camera looks at (default: the bounding box's centre).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub target: Option<String>,
    /// The camera's up direction.
    #[arg(long, value_name = "X,Y,Z", default_value = "0,1,0", allow_hyphen_values = true)]
    pub up: String,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 40.0)]
    pub fov: f32,
    /// Image size WxH (or N for a square).
    #[arg(long, default_value = "1024x1024")]
    pub size: String,
    /// Stratified sub-pixel samples per pixel.
    #[arg(long, default_value_t = 4)]
    pub spp: usize,
    /// What pixels that miss the mesh show: probe, black, or R,G,B.
    #[arg(long, default_value = "probe")]
    pub background: String,
    /// Exposure in stops, for the PNG.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub exposure: f32,
    /// Tone curve for the PNG.
    #[arg(long, value_enum, default_value_t)]
    pub tonemap: TonemapArg,
    /// The view, tone-mapped and sRGB-encoded: .png.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Also the linear view, for comparisons: .exr.
    #[arg(long)]
    pub exr: Option<PathBuf>,
    /// Also N frames orbiting the up axis through the target, as NAME_000.png … and NAME.gif.
    #[arg(long, value_name = "N")]
    pub turntable: Option<usize>,
    /// Write a JSON report: camera, method, timings.
    #[arg(long)]
    pub report: Option<PathBuf>,
}
