//! Command-line arguments: clap definitions only. Every value is typed and validated here
//! (`values.rs`), shared flags come in flattened groups, and commands get library types
//! through `From`.

use std::path::{Path, PathBuf};

use clap::{Args, Parser, Subcommand, ValueEnum};
use relume_probe::Mapping;

use crate::values::{self, Background, Crop, Size};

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
    Prefilter(Box<PrefilterArgs>),
    /// Rasterise a mesh in UV space: per-texel position, normal, coverage, triangle.
    Raster(RasterArgs),
    /// Solve for the diffuse map: albedo from a captured radiance texture and a probe.
    Delight(Box<DelightArgs>),
    /// Relight a diffuse map in texture space under a new probe.
    Relight(Box<RelightArgs>),
    /// Render camera views of the mesh, relit or with its raw texture.
    Render(Box<RenderArgs>),
    /// Where the mesh shades itself: visibility classes, ambient occlusion and bent normals.
    Visibility(Box<VisibilityArgs>),
    /// Gather a mesh and its diffuse maps, one per texture page, into one relightable .glb.
    Asset(Box<AssetArgs>),
    /// Make HDR images from photos.
    #[command(subcommand)]
    Hdr(HdrCommand),
    /// Run the pipeline on generated inputs; needs no files.
    Demo(DemoArgs),
}

/// `relume hdr ...`
#[derive(Subcommand, Debug)]
pub enum HdrCommand {
    /// Merge bracketed photos (JPEG, PNG, TIFF) into one HDR image.
    Merge(Box<HdrMergeArgs>),
}

/// `relume hdr merge`
#[derive(Args, Debug)]
pub struct HdrMergeArgs {
    /// The bracketed photos of one scene, in any order.
    #[arg(required = true, num_args = 1..)]
    pub photos: Vec<PathBuf>,
    /// The HDR output: .exr or .hdr (.pfm too); a .png, which would clip it, is refused.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// The camera's response: srgb, linear, recover (solve it from these photos), or a JSON
    /// file saved by --save-response; default, recover for 8-bit photos and linear for 16-bit.
    #[arg(long, value_name = "srgb|linear|recover|FILE", value_parser = values::response)]
    pub response: Option<values::ResponseArg>,
    /// Exposure times in seconds, one per photo in order, when their EXIF has none.
    #[arg(long, value_name = "T1,T2,...", value_parser = values::times)]
    pub exposures: Option<values::Times>,
    /// Save the response as JSON, to reuse with --response for every shoot with this camera.
    #[arg(long, value_name = "FILE")]
    pub save_response: Option<PathBuf>,
    /// Smoothness weight λ of the response recovery.
    #[arg(long, value_name = "L", default_value_t = relume_capture::response::DEFAULT_LAMBDA, value_parser = values::positive_f64)]
    pub lambda: f64,
    /// Patches of pixels sampled for the recovery.
    #[arg(long, value_name = "N", default_value_t = relume_capture::DEFAULT_SAMPLES, value_parser = values::patches)]
    pub samples: usize,
    /// Skip aligning hand-held photos (on by default: Ward's median threshold bitmaps, up to
    /// 63 pixels of shift).
    #[arg(long)]
    pub no_align: bool,
    /// Accept pixels clipped in every photo without the warning.
    #[arg(long)]
    pub allow_clipped: bool,
    /// EXR sample type of the output; float, since a sun can exceed half's 65504. Default float.
    #[arg(long, value_enum)]
    pub pixel_type: Option<PixelTypeArg>,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// The report.
    #[command(flatten)]
    pub report: ReportOutput,
}

/// `relume probe ...`
#[derive(Subcommand, Debug)]
pub enum ProbeCommand {
    /// Report a probe's format, mapping, radiance statistics and power.
    Info(Box<InfoArgs>),
    /// Resample a probe into another mapping or size.
    Convert(Box<ConvertArgs>),
    /// Find a mirror ball in a photo: its circle, and the square --ball-crop takes.
    FindBall(Box<FindBallArgs>),
    /// Merge two photos of one mirror ball, taken from directions apart, into a lat-long probe.
    MergeBalls(Box<MergeBallsArgs>),
}

/// `relume probe find-ball`
#[derive(Args, Debug)]
pub struct FindBallArgs {
    /// The photo (HDR or LDR).
    pub photo: PathBuf,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `relume probe merge-balls`
#[derive(Args, Debug)]
pub struct MergeBallsArgs {
    /// View A: its camera's direction becomes the probe's +Z.
    pub a: PathBuf,
    /// View B: taken from A's camera direction turned by --angle about +Y.
    pub b: PathBuf,
    /// Degrees from view A's camera to view B's about +Y (right-hand rule: at 90, B stands
    /// where A's +X points).
    #[arg(long, value_name = "DEG", value_parser = values::finite, allow_negative_numbers = true)]
    pub angle: f32,
    /// Search this many degrees either side of --angle for the angle where the views agree
    /// best.
    #[arg(long, value_name = "DEG", default_value_t = 0.0, value_parser = values::finite)]
    pub refine_angle: f32,
    /// Each view's ball square: once for both, or twice (A's, then B's); X,Y,W,H or auto.
    #[arg(long, value_name = "X,Y,W,H|auto", value_parser = values::crop, num_args = 1, action = clap::ArgAction::Append)]
    pub ball_crop: Vec<Crop>,
    /// The lat-long output's width; default, about the balls' own resolution.
    #[arg(long, value_name = "N")]
    pub size: Option<usize>,
    /// Degrees about each view's camera that the view leaves to the other: the camera and the
    /// photographer stand there.
    #[arg(long, value_name = "DEG", default_value_t = 20.0, value_parser = values::positive)]
    pub camera_cone: f32,
    /// The probe: .exr, .hdr, .pfm.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// EXR sample type of the output. Default float.
    #[arg(long, value_enum)]
    pub pixel_type: Option<PixelTypeArg>,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// The report.
    #[command(flatten)]
    pub report: ReportOutput,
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

impl From<PixelTypeArg> for relume_probe::io::PixelType {
    fn from(p: PixelTypeArg) -> Self {
        match p {
            PixelTypeArg::Float => relume_probe::io::PixelType::F32,
            PixelTypeArg::Half => relume_probe::io::PixelType::F16,
        }
    }
}

/// How a probe file is read and placed in the world.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Probe")]
pub struct ProbeInput {
    /// The input mapping; detected from EXR metadata or the aspect ratio when absent, and
    /// cube-faces for a path that holds `{face}`.
    #[arg(long = "mapping", alias = "from", value_enum)]
    pub mapping: Option<MappingArg>,
    /// Lat-long orientation preset of the input. Default: the one relume recorded in the EXR
    /// (`probe convert --to-convention`), else openexr.
    #[arg(long, value_enum)]
    pub convention: Option<ConventionArg>,
    /// Rotate the probe about +Y by this many degrees (right-hand rule: 90 takes +Z to +X).
    #[arg(long, value_name = "DEG", default_value_t = 0.0, value_parser = values::finite, allow_negative_numbers = true)]
    pub yaw: f32,
    /// Rotate the probe further by Euler angles X,Y,Z in degrees (about world X, then Y, then Z).
    #[arg(long, value_name = "X,Y,Z", value_parser = values::triple, allow_hyphen_values = true)]
    pub probe_rotate: Option<glam::Vec3>,
    /// Multiply the probe's radiance by S, to bring it to the texture's units.
    #[arg(long, value_name = "S", default_value_t = 1.0, value_parser = values::scale, allow_negative_numbers = true)]
    pub probe_scale: f32,
    /// Cut the ball out of a larger photo first: X,Y,W,H in pixels (fractions allowed, as
    /// `probe find-ball` prints them), or auto to find it.
    #[arg(long, value_name = "X,Y,W,H|auto", value_parser = values::crop)]
    pub ball_crop: Option<Crop>,
    /// Primaries other than Rec.709 (EXR chromaticities, a .hdr's PRIMARIES): keep the stored
    /// RGB or convert to Rec.709.
    #[arg(long, value_enum, default_value_t)]
    pub chromaticities: ChromaticitiesArg,
    /// Negative pixels, as lossy EXR encodings leave beside a sun: keep them in every integral
    /// (warned above 0.1% of the power, refused above 5%), clamp them to 0, or refuse any.
    #[arg(long, value_enum, default_value_t)]
    pub negatives: NegativesArg,
    /// The EXR layer to read: a part's name, or a channel prefix such as Blender's
    /// `ViewLayer.Combined`; default, the plain R, G, B.
    #[arg(long, value_name = "NAME")]
    pub layer: Option<String>,
}

/// What to do with a probe's negative pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum NegativesArg {
    /// Integrate them as they are: a lossy codec's negative lobes balance the overshoot around them.
    #[default]
    Keep,
    /// Set negative channels to 0 (adds their energy back as light).
    Clamp,
    /// Refuse a probe with any negative pixel.
    Error,
}

/// Rules for every image a command reads: probes, textures, masks.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Input images")]
pub struct ImageInput {
    /// Set NaN, Inf and negative channels of every input image to 0 instead of failing; a
    /// pixel's other channels keep their values.
    #[arg(long)]
    pub sanitize: bool,
    /// Refuse any input image with more pixels than this, before allocating it.
    #[arg(long, value_name = "N", default_value_t = relume_probe::io::DEFAULT_MAX_PIXELS)]
    pub max_pixels: u64,
}

/// What a run may spend.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Resources")]
pub struct Resources {
    /// Refuse a run whose estimated peak memory passes this (512M, 2G…), before it allocates;
    /// default, three quarters of physical memory.
    #[arg(long, value_name = "SIZE", value_parser = crate::memory::bytes)]
    pub max_memory: Option<crate::memory::Bytes>,
}

impl Resources {
    /// The limit asked for, or the default.
    pub fn limit(&self) -> crate::memory::Bytes {
        self.max_memory.unwrap_or_else(crate::memory::default_limit)
    }
}

/// A JSON report.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Outputs")]
pub struct ReportOutput {
    /// Write a JSON report: what was done, what it cost, what was noticed.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
}

/// The gutter grown around UV islands.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Outputs")]
pub struct GutterOption {
    /// Texels of gutter grown around the UV islands, so that filtering across seams reads surface.
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub gutter: usize,
}

/// Whether the error of a named method is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum EstimateArg {
    /// Against the reference, on the validation normals.
    #[default]
    On,
    /// Not at all: the report has no estimate.
    Off,
}

/// How much of the mesh's own shadowing to model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum VisibilityArg {
    /// Classify the texels, and trace only those whose occluders could matter.
    #[default]
    Auto,
    /// Trace every texel that has geometry above it.
    On,
    /// The paper's model: the mesh casts no shadow on itself.
    Off,
}

/// Self-shadowing.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Visibility")]
pub struct VisibilityOption {
    /// The light the mesh blocks from itself: auto (trace only where it could matter), on
    /// (trace wherever geometry stands above a texel), off (the paper's model).
    #[arg(long, value_enum, default_value_t)]
    pub visibility: VisibilityArg,
    /// Whether `--visibility` was typed, read as [`MethodArgs::given`] is: a render of the raw
    /// texture alone runs no pass, and names one typed.
    #[arg(skip)]
    pub typed: bool,
}

/// The light the mesh throws on itself, when delighting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum InterreflectionArg {
    /// Add to each texel's light what the captured texture sends it from the mesh's other points.
    #[default]
    Captured,
    /// The mesh throws no light on itself (as the previous release solved it).
    Off,
}

/// Interreflection, when delighting.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Visibility")]
pub struct InterreflectionOption {
    /// The light the mesh throws on itself: captured (read from the captured texture where
    /// the blocked rays land; needs --visibility auto or on) or off. Default captured.
    #[arg(long, value_enum)]
    pub interreflection: Option<InterreflectionArg>,
}

impl InterreflectionOption {
    /// `--interreflection`, or captured. Optional as typed, so that one typed with
    /// `--visibility off`, which leaves it nothing to read, can be named.
    pub fn interreflection(&self) -> InterreflectionArg {
        self.interreflection.unwrap_or_default()
    }
}

/// Interreflection, when relighting.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Visibility")]
pub struct BouncesOption {
    /// Bounces of the mesh's own light: auto (until no texel changes by 0.1%, at most 16) or
    /// N; 0 is direct light only. Needs --visibility auto or on. Default auto.
    #[arg(long, value_name = "N|auto", value_parser = values::bounces)]
    pub bounces: Option<relume_visibility::Bounces>,
}

impl BouncesOption {
    /// `--bounces`, or auto. Optional as typed, so that one typed with `--visibility off`,
    /// which leaves it no mesh light to bounce, can be named.
    pub fn bounces(&self) -> relume_visibility::Bounces {
        self.bounces.unwrap_or(relume_visibility::Bounces::Auto)
    }
}

/// How a linear image becomes a PNG preview.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Preview")]
pub struct Preview {
    /// Preview exposure in stops, or auto: the image's log-average luminance at middle grey
    /// (PNG output only; the report gives the exposure chosen). Default auto.
    #[arg(long, value_name = "EV|auto", value_parser = values::exposure, allow_negative_numbers = true)]
    pub exposure: Option<values::Exposure>,
    /// Preview tone curve (PNG output only). Default aces.
    #[arg(long, value_enum)]
    pub tonemap: Option<TonemapArg>,
}

impl Preview {
    /// `--exposure`, or auto. Optional as typed, so that one typed for a run that writes no
    /// PNG can be named.
    pub fn exposure(&self) -> values::Exposure {
        self.exposure.unwrap_or(values::Exposure::Auto)
    }

    /// `--tonemap`, or ACES.
    pub fn tonemap(&self) -> TonemapArg {
        self.tonemap.unwrap_or_default()
    }
}

/// `relume probe info`
#[derive(Args, Debug)]
pub struct InfoArgs {
    /// The probe files (for cube-faces, a path holding `{face}`), each read as the flags say.
    #[arg(value_name = "FILE", required = true, num_args = 1..)]
    pub files: Vec<PathBuf>,
    /// How to read them.
    #[command(flatten)]
    pub input: ProbeInput,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// Print JSON instead of text: one object for one file, an array for several.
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
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// The output file: .exr, .hdr, .pfm, or .png for a tone-mapped preview.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// The output mapping.
    #[arg(long, value_enum)]
    pub to: MappingArg,
    /// Output size: N (lat-long width, ball side, or cube face) or WxH; default: about the
    /// input's angular resolution.
    #[arg(long, value_parser = values::size)]
    pub size: Option<Size>,
    /// Lat-long orientation preset of the output, recorded in an .exr so that it reads back
    /// as written.
    #[arg(long, value_enum, default_value_t)]
    pub to_convention: ConventionArg,
    /// EXR sample type of the output; float, since a sun can exceed half's 65504. Default float.
    #[arg(long, value_enum)]
    pub pixel_type: Option<PixelTypeArg>,
    /// How the PNG preview looks.
    #[command(flatten)]
    pub preview: Preview,
    /// What it may spend.
    #[command(flatten)]
    pub resources: Resources,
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
#[command(next_help_heading = "Irradiance method")]
pub struct MethodArgs {
    /// The method.
    #[arg(long, value_enum, default_value_t = MethodArg::Auto)]
    pub method: MethodArg,
    /// Maximum relative error for auto, and the bar the report holds every method to: a
    /// fraction below 1, or a percentage (0.01 or 1%).
    #[arg(long, default_value_t = 0.01, value_parser = values::tolerance, allow_negative_numbers = true)]
    pub tolerance: f64,
    /// Measure the method's error against the reference (on), or skip the reference and report
    /// no estimate (off; not with --method auto, which chooses by it).
    #[arg(long, value_enum, default_value_t)]
    pub estimate: EstimateArg,
    /// SH order (sh; the remainder of hybrid; the --sh-json output).
    #[arg(long, default_value_t = 2, value_parser = values::sh_order, help_heading = "Spherical harmonics (sh, hybrid)")]
    pub order: usize,
    /// SH window against ringing.
    #[arg(long, value_enum, default_value_t, help_heading = "Spherical harmonics (sh, hybrid)")]
    pub window: WindowArg,
    /// Monte Carlo samples per normal.
    #[arg(long, default_value_t = 256, value_parser = values::mc_samples, help_heading = "Monte Carlo (mc)")]
    pub samples: usize,
    /// Monte Carlo direction sampling.
    #[arg(long, value_enum, default_value_t, help_heading = "Monte Carlo (mc)")]
    pub sampling: SamplingArg,
    /// Monte Carlo radiance lookups.
    #[arg(long, value_enum, default_value_t, help_heading = "Monte Carlo (mc)")]
    pub lookup: LookupArg,
    /// Exact quadrature after averaging the probe down by 2^K (exact; table; hybrid's exact remainder).
    #[arg(long, value_name = "K", default_value_t = 0, value_parser = values::level, help_heading = "Exact quadrature (exact, table)")]
    pub level: u32,
    /// Table: texels along each cube face.
    #[arg(long, default_value_t = relume_prefilter::auto::TABLE_FACE, value_parser = values::table_face, help_heading = "Exact quadrature (exact, table)")]
    pub face: usize,
    /// Hybrid: how the remainder is integrated.
    #[arg(long, value_enum, default_value_t, help_heading = "Hybrid")]
    pub remainder: RemainderArg,
    /// Hybrid: at most this many sources.
    #[arg(long, default_value_t = 4, help_heading = "Hybrid")]
    pub sources: usize,
    /// Hybrid: a source pixel is at least this many times the mean luminance.
    #[arg(long, default_value_t = 20.0, value_parser = values::positive, allow_negative_numbers = true, help_heading = "Hybrid")]
    pub threshold: f32,
    /// The method's settings that were typed, not defaulted: [`Cli::parse_all`] reads them
    /// from clap's matches, since the derived values cannot tell a default from a flag.
    #[arg(skip)]
    pub given: Vec<Setting>,
    /// Which of `--method`, `--tolerance` and `--estimate` were typed, as flags, read as
    /// `given` is: where no method runs, they too change nothing.
    #[arg(skip)]
    pub choice_given: Vec<&'static str>,
}

/// A method's setting, by its flag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setting {
    /// `--order`.
    Order,
    /// `--window`.
    Window,
    /// `--samples`.
    Samples,
    /// `--sampling`.
    Sampling,
    /// `--lookup`.
    Lookup,
    /// `--level`.
    Level,
    /// `--face`.
    Face,
    /// `--remainder`.
    Remainder,
    /// `--sources`.
    Sources,
    /// `--threshold`.
    Threshold,
}

impl Setting {
    /// Every setting.
    pub const ALL: [Setting; 10] = [
        Setting::Order,
        Setting::Window,
        Setting::Samples,
        Setting::Sampling,
        Setting::Lookup,
        Setting::Level,
        Setting::Face,
        Setting::Remainder,
        Setting::Sources,
        Setting::Threshold,
    ];

    /// Its argument's id, the field's name, as clap knows it.
    pub fn id(self) -> &'static str {
        match self {
            Setting::Order => "order",
            Setting::Window => "window",
            Setting::Samples => "samples",
            Setting::Sampling => "sampling",
            Setting::Lookup => "lookup",
            Setting::Level => "level",
            Setting::Face => "face",
            Setting::Remainder => "remainder",
            Setting::Sources => "sources",
            Setting::Threshold => "threshold",
        }
    }
}

impl Cli {
    /// Parses the command line, or exits with clap's message, and records which of the method's
    /// settings were typed.
    pub fn parse_all() -> Cli {
        use clap::{CommandFactory, FromArgMatches};
        let matches = Cli::command().get_matches();
        let mut cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
        let mut leaf = &matches;
        while let Some((_, sub)) = leaf.subcommand() {
            leaf = sub;
        }
        let typed = |id: &str| leaf.value_source(id) == Some(clap::parser::ValueSource::CommandLine);
        if let Some(method) = cli.command.method_mut() {
            method.given = Setting::ALL.into_iter().filter(|s| typed(s.id())).collect();
            method.choice_given =
                CHOICE_FLAGS.iter().filter(|(id, _)| typed(id)).map(|(_, flag)| *flag).collect();
        }
        if let Command::Render(r) = &mut cli.command {
            r.visibility.typed = typed("visibility");
        }
        if let Command::Visibility(v) = &mut cli.command {
            v.probe_flags = PROBE_FLAGS.iter().filter(|(id, _)| typed(id)).map(|(_, flag)| *flag).collect();
        }
        cli
    }
}

/// The ids of [`MethodArgs`]'s arguments that choose the method rather than set it, with their
/// flags.
const CHOICE_FLAGS: [(&str, &str); 3] =
    [("method", "--method"), ("tolerance", "--tolerance"), ("estimate", "--estimate")];

/// The ids of [`ProbeInput`]'s arguments, with their flags.
const PROBE_FLAGS: [(&str, &str); 9] = [
    ("mapping", "--mapping"),
    ("convention", "--convention"),
    ("yaw", "--yaw"),
    ("probe_rotate", "--probe-rotate"),
    ("probe_scale", "--probe-scale"),
    ("ball_crop", "--ball-crop"),
    ("chromaticities", "--chromaticities"),
    ("negatives", "--negatives"),
    ("layer", "--layer"),
];

impl Command {
    /// The method flags of a command that computes irradiance.
    fn method_mut(&mut self) -> Option<&mut MethodArgs> {
        match self {
            Command::Prefilter(a) => Some(&mut a.method),
            Command::Delight(a) => Some(&mut a.method),
            Command::Relight(a) => Some(&mut a.lighting.method),
            Command::Render(a) => Some(&mut a.lighting.method),
            _ => None,
        }
    }
}

/// `relume prefilter`
#[derive(Args, Debug)]
pub struct PrefilterArgs {
    /// The probe file.
    pub probe: PathBuf,
    /// How to read it.
    #[command(flatten)]
    pub input: ProbeInput,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// How to compute irradiance.
    #[command(flatten)]
    pub method: MethodArgs,
    /// Irradiance map (E/π): .exr, .hdr, .pfm, or .png for a preview.
    #[arg(short = 'o', long = "output", help_heading = "Outputs")]
    pub output: Option<PathBuf>,
    /// Mapping of the irradiance map.
    #[arg(long, value_enum, default_value_t = MappingArg::Latlong, help_heading = "Outputs")]
    pub to: MappingArg,
    /// Size of the irradiance map: N or WxH (default 128x64 for lat-long, 64 for the others).
    #[arg(long, value_parser = values::size, help_heading = "Outputs")]
    pub size: Option<Size>,
    /// EXR sample type of the irradiance map. Default float.
    #[arg(long, value_enum, help_heading = "Outputs")]
    pub pixel_type: Option<PixelTypeArg>,
    /// Write the radiance SH coefficients of --order as JSON.
    #[arg(long, value_name = "FILE", help_heading = "Outputs")]
    pub sh_json: Option<PathBuf>,
    /// A JSON report: method, parameters, timings, estimated error, negativity.
    #[command(flatten)]
    pub report: ReportOutput,
    /// What it may spend.
    #[command(flatten)]
    pub resources: Resources,
    /// How the PNG preview looks.
    #[command(flatten)]
    pub preview: Preview,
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
#[derive(Args, Debug, Clone, PartialEq)]
#[command(next_help_heading = "Mesh")]
pub struct MeshInput {
    /// Normal source.
    #[arg(long, value_enum, default_value_t)]
    pub normals: NormalsArg,
    /// The UV set: TEXCOORD_N of a glTF (an OBJ has only set 0).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub uv_set: u32,
    /// Only this object or group (OBJ), or this node or mesh and what hangs below it (glTF).
    #[arg(long)]
    pub object: Option<String>,
    /// Only the faces of this material (an OBJ's `usemtl`, a glTF material's name): one texture
    /// page of an export that writes several.
    #[arg(long, value_name = "NAME")]
    pub material: Option<String>,
    /// Only the faces in this UDIM tile (1001 + column + 10 · row), their UVs moved into
    /// [0, 1]: one tile's texture of a UDIM layout.
    #[arg(long, value_name = "TILE", value_parser = values::udim)]
    pub udim: Option<u32>,
    /// UVs outside [0, 1]: wrap them as OBJ and glTF repeat textures, clip to the one tile
    /// [0, 1] as a single-tile baker does, or refuse the mesh.
    #[arg(long, value_enum, default_value_t)]
    pub uv_outside: UvOutsideArg,
    /// The old name of `--uv-outside wrap`, now the default.
    #[arg(long, hide = true, conflicts_with = "uv_outside")]
    pub uv_wrap: bool,
    /// Refuse meshes with more triangles than this.
    #[arg(long, value_name = "N", default_value_t = relume_raster::mesh::DEFAULT_MAX_TRIANGLES, value_parser = values::limit)]
    pub max_triangles: usize,
}

/// Arguments of `relume asset`.
#[derive(Args, Debug, Clone)]
#[command(group(clap::ArgGroup::new("texture").required(true).args(["albedo", "page"])))]
pub struct AssetArgs {
    /// The mesh, with UVs: .obj, .gltf or .glb.
    #[arg(long)]
    pub mesh: PathBuf,
    /// How to read the mesh.
    #[command(flatten)]
    pub mesh_input: MeshInput,
    /// The diffuse map of the whole mesh (or of the part --object, --material or --udim
    /// picks), as `relume delight` writes it.
    #[arg(long, value_name = "FILE", help_heading = "Texture", conflicts_with = "page")]
    pub albedo: Option<PathBuf>,
    /// One texture page's diffuse map, PAGE=FILE: PAGE is a material (an OBJ's `usemtl`, a
    /// glTF material's name) or a UDIM tile (1001 to 1999). Repeat it for each page.
    #[arg(long, value_name = "PAGE=FILE", value_parser = values::page, help_heading = "Texture", conflicts_with_all = ["material", "udim"])]
    pub page: Vec<Page>,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// The asset: a .glb file.
    #[arg(short, long, value_name = "FILE.glb")]
    pub output: PathBuf,
    /// What it may spend.
    #[command(flatten)]
    pub resources: Resources,
}

/// A texture page: the faces it holds, and its texture (a diffuse map, or a capture).
#[derive(Clone, Debug, PartialEq)]
pub struct Page {
    /// The faces.
    pub faces: PageFaces,
    /// The texture.
    pub file: PathBuf,
}

/// The faces of a texture page.
#[derive(Clone, Debug, PartialEq)]
pub enum PageFaces {
    /// Those of a material.
    Material(String),
    /// Those of a UDIM tile.
    Tile(u32),
}

impl MeshInput {
    /// The flags that pick a part of the mesh, as typed: `--object "Body"`, `--udim 1002`.
    pub fn part_flags(&self) -> Vec<String> {
        let names = [("--object", &self.object), ("--material", &self.material)];
        let mut flags: Vec<String> = names
            .into_iter()
            .filter_map(|(flag, name)| Some(format!("{flag} {:?}", name.as_ref()?)))
            .collect();
        flags.extend(self.udim.map(|tile| format!("--udim {tile}")));
        flags
    }

    /// These flags without those that pick a part: how the whole mesh is read.
    pub fn whole(&self) -> MeshInput {
        MeshInput { object: None, material: None, udim: None, ..self.clone() }
    }

    /// These flags, picking the faces of one texture page.
    pub fn page(&self, faces: &PageFaces) -> MeshInput {
        match faces {
            PageFaces::Material(name) => MeshInput { material: Some(name.clone()), ..self.clone() },
            PageFaces::Tile(tile) => MeshInput { udim: Some(*tile), ..self.clone() },
        }
    }

    /// The name of the texture page these flags pick, for an asset's material: the material,
    /// or the UDIM tile, or `albedo` for the whole mesh.
    pub fn page_name(&self) -> String {
        match (&self.material, self.udim) {
            (Some(name), _) => name.clone(),
            (None, Some(tile)) => tile.to_string(),
            (None, None) => "albedo".to_string(),
        }
    }
}

/// What to do with UVs outside [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum UvOutsideArg {
    /// Wrap around, as a repeating texture does.
    #[default]
    Wrap,
    /// Keep only what lies inside [0, 1].
    Clip,
    /// Refuse the mesh.
    Error,
}

impl From<UvOutsideArg> for relume_raster::UvRange {
    fn from(u: UvOutsideArg) -> Self {
        match u {
            UvOutsideArg::Wrap => relume_raster::UvRange::Wrap,
            UvOutsideArg::Clip => relume_raster::UvRange::Clip,
            UvOutsideArg::Error => relume_raster::UvRange::Reject,
        }
    }
}

/// `relume raster`
#[derive(Args, Debug)]
pub struct RasterArgs {
    /// The mesh: .obj, .gltf or .glb.
    #[arg(value_name = "MESH", required_unless_present = "mesh_flag", conflicts_with = "mesh_flag")]
    mesh: Option<PathBuf>,
    /// The mesh, named as the other commands name it: `--mesh MESH` is `MESH`.
    #[arg(long = "mesh", id = "mesh_flag", value_name = "MESH")]
    mesh_flag: Option<PathBuf>,
    /// How to read it.
    #[command(flatten)]
    pub input: MeshInput,
    /// Texture size: N (square) or WxH.
    #[arg(long, value_parser = values::size)]
    pub size: Size,
    /// The gutter.
    #[command(flatten)]
    pub gutter: GutterOption,
    /// Output folder, created if missing (its parent must exist).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// What it may spend.
    #[command(flatten)]
    pub resources: Resources,
}

impl RasterArgs {
    /// The mesh, given either way; clap requires exactly one.
    pub fn mesh(&self) -> &Path {
        self.mesh.as_deref().or(self.mesh_flag.as_deref()).unwrap_or(Path::new(""))
    }
}

/// `relume visibility`
#[derive(Args, Debug)]
pub struct VisibilityArgs {
    /// The mesh, with UVs: .obj, .gltf or .glb.
    #[arg(long)]
    pub mesh: PathBuf,
    /// How to read it.
    #[command(flatten)]
    pub input: MeshInput,
    /// Texture size: N (square) or WxH.
    #[arg(long, value_parser = values::size, default_value = "1024")]
    pub size: Size,
    /// A probe to classify under (the horizon bound weighs its light); without it, a white sky.
    #[arg(long, help_heading = "Probe")]
    pub probe: Option<PathBuf>,
    /// How to read the probe.
    #[command(flatten)]
    pub probe_input: ProbeInput,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// The share of a texel's light below which low occluders are treated as open: a fraction
    /// or a percentage (0.005 or 0.5%).
    #[arg(long, default_value_t = 0.005, value_parser = values::fraction, allow_negative_numbers = true)]
    pub tolerance: f32,
    /// The gutter grown around the maps' UV islands.
    #[command(flatten)]
    pub gutter: GutterOption,
    /// Output folder, created if missing (its parent must exist).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// What it may spend.
    #[command(flatten)]
    pub resources: Resources,
    /// The probe flags that were typed, which [`Cli::parse_all`] reads from clap's matches:
    /// without `--probe` they read nothing.
    #[arg(skip)]
    pub probe_flags: Vec<&'static str>,
}

/// How the captured texture relates to the probe's units.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Texture")]
pub struct TextureUnits {
    /// Texture exposure in stops relative to the probe: L = texture · S · 2^EV.
    #[arg(long, value_name = "EV", default_value_t = 0.0, value_parser = values::stops, allow_negative_numbers = true)]
    pub texture_exposure: f32,
    /// Texture scale relative to the probe: L = texture · S · 2^EV.
    #[arg(long, value_name = "S", default_value_t = 1.0, value_parser = values::scale, allow_negative_numbers = true)]
    pub scale: f32,
    /// An LDR texel with any channel at or above this 8-bit code is clipped and not solved; `off`
    /// trusts every code (a saturated colour, not an over-exposed one). Default 255.
    #[arg(long, value_name = "N|off", value_parser = values::clip_level)]
    pub clip_level: Option<values::ClipLevel>,
}

impl TextureUnits {
    /// The gain S · 2^EV.
    pub fn gain(&self) -> f32 {
        self.scale * self.texture_exposure.exp2()
    }

    /// `--clip-level`, or its default: a texel at the LDR maximum is clipped. Optional as
    /// typed, so that one typed for an HDR texture, which has no codes, can be named.
    pub fn clip_level(&self) -> values::ClipLevel {
        self.clip_level.unwrap_or(values::ClipLevel(Some(u8::MAX)))
    }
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
    /// The captured radiance texture: .exr, .hdr, .pfm or float .tif (linear), .png, .jpg or
    /// 8- and 16-bit .tif (sRGB), or a .glb/.gltf whose embedded base-colour texture is the
    /// capture (a photogrammetry export; one whose materials each have a name and a texture is
    /// solved page by page, as --page solves them).
    #[arg(long, help_heading = "Texture", required_unless_present = "page")]
    pub radiance: Option<PathBuf>,
    /// One texture page's captured radiance, PAGE=FILE: PAGE is a material (an OBJ's `usemtl`,
    /// a glTF material's name) or a UDIM tile (1001 to 1999). Repeat it for each page: every
    /// page is solved at once, so the light one throws on another is accounted, and each
    /// output is written per page, its name followed by _PAGE (albedo_skin.exr).
    #[arg(long, value_name = "PAGE=FILE", value_parser = values::page, help_heading = "Texture", conflicts_with_all = ["radiance", "material", "udim", "emission", "reference_mask"])]
    pub page: Vec<Page>,
    /// Emitted radiance Le to subtract, the texture's size and units.
    #[arg(long, help_heading = "Texture")]
    pub emission: Option<PathBuf>,
    /// The texture's units.
    #[command(flatten)]
    pub units: TextureUnits,
    /// The probe of the object's surroundings.
    #[arg(long, help_heading = "Probe")]
    pub probe: PathBuf,
    /// How to read the probe.
    #[command(flatten)]
    pub probe_input: ProbeInput,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// How to compute irradiance.
    #[command(flatten)]
    pub method: MethodArgs,
    /// Self-shadowing.
    #[command(flatten)]
    pub visibility: VisibilityOption,
    /// The light the mesh throws on itself.
    #[command(flatten)]
    pub interreflection: InterreflectionOption,
    /// Texels with E below this fraction of the largest E over the mesh are invalid (0.01 or
    /// 1%).
    #[arg(long, value_name = "F", default_value_t = relume_albedo::DEFAULT_FLOOR, value_parser = values::fraction, allow_negative_numbers = true, help_heading = "Solve")]
    pub irradiance_floor: f32,
    /// Leave invalid texels black instead of filling them from their neighbours.
    #[arg(long, help_heading = "Solve")]
    pub no_fill: bool,
    /// Clamp albedo above 1 (it is always counted and reported).
    #[arg(long, help_heading = "Solve")]
    pub clamp: bool,
    /// Known albedo of the material under --reference-mask (a grey card: 0.18).
    #[arg(long, value_name = "VALUE", requires = "reference_mask", value_parser = values::albedo, allow_negative_numbers = true, help_heading = "Solve")]
    pub reference_albedo: Option<f32>,
    /// Texels of the reference material: an image the texture's size, white where it is.
    #[arg(long, value_name = "MASK", requires = "reference_albedo", help_heading = "Solve")]
    pub reference_mask: Option<PathBuf>,
    /// The gutter.
    #[command(flatten)]
    pub gutter: GutterOption,
    /// The albedo: .exr, .hdr or .pfm, linear; or .png (sRGB).
    #[arg(short = 'o', long = "output", help_heading = "Outputs")]
    pub output: PathBuf,
    /// EXR sample type of the albedo and confidence maps. Half's steps (at most 0.05% of the
    /// value) are far finer than the solve's accuracy, and it writes twice as fast as float.
    /// Default half.
    #[arg(long, value_enum, help_heading = "Outputs")]
    pub pixel_type: Option<PixelTypeArg>,
    /// Also write an sRGB PNG of the albedo.
    #[arg(long, value_name = "FILE", help_heading = "Outputs")]
    pub png: Option<PathBuf>,
    /// Also write the per-texel confidence in [0, 1].
    #[arg(long, value_name = "FILE", help_heading = "Outputs")]
    pub confidence: Option<PathBuf>,
    /// Also write the relightable asset: the mesh (the part --object and --material pick) with
    /// the albedo as its base-colour texture, as binary glTF that Blender, three.js and game
    /// engines open.
    #[arg(long, value_name = "FILE.glb", help_heading = "Outputs")]
    pub glb: Option<PathBuf>,
    /// A JSON report: method, error estimate, texel counts, albedo statistics, timings.
    #[command(flatten)]
    pub report: ReportOutput,
    /// What it may spend.
    #[command(flatten)]
    pub resources: Resources,
}

/// The lighting of a relit asset: the new probe and how its irradiance is computed.
#[derive(Args, Debug, Clone)]
pub struct Lighting {
    /// The new probe.
    #[arg(long, help_heading = "Probe")]
    pub probe: PathBuf,
    /// How to read the probe.
    #[command(flatten)]
    pub probe_input: ProbeInput,
    /// How to compute irradiance.
    #[command(flatten)]
    pub method: MethodArgs,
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
    /// The diffuse map (albedo), as `relume delight` writes it; without it, a glTF's own base
    /// colour.
    #[arg(long, help_heading = "Texture")]
    pub albedo: Option<PathBuf>,
    /// Emitted radiance Le to add, the albedo's size.
    #[arg(long, help_heading = "Texture")]
    pub emission: Option<PathBuf>,
    /// One texture page's diffuse map, PAGE=FILE: PAGE is a material (an OBJ's `usemtl`, a
    /// glTF material's name) or a UDIM tile (1001 to 1999). Repeat it for each page: every
    /// page is relit at once, so the light one throws on another is there, and each output is
    /// written per page, its name followed by _PAGE (relit_skin.exr). A glTF whose materials
    /// each have a name and a texture is relit so without it.
    #[arg(long, value_name = "PAGE=FILE", value_parser = values::page, help_heading = "Texture", conflicts_with_all = ["albedo", "emission", "material", "udim"])]
    pub page: Vec<Page>,
    /// The new lighting.
    #[command(flatten)]
    pub lighting: Lighting,
    /// Self-shadowing under the new probe.
    #[command(flatten)]
    pub visibility: VisibilityOption,
    /// The light the mesh throws on itself.
    #[command(flatten)]
    pub bounces: BouncesOption,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// The gutter.
    #[command(flatten)]
    pub gutter: GutterOption,
    /// The relit radiance texture: .exr, .hdr or .pfm (linear), or .png for a preview as --png
    /// writes it.
    #[arg(short = 'o', long = "output", help_heading = "Outputs")]
    pub output: PathBuf,
    /// EXR sample type of the relit texture. Default float.
    #[arg(long, value_enum, help_heading = "Outputs")]
    pub pixel_type: Option<PixelTypeArg>,
    /// Also write a tone-mapped sRGB PNG preview.
    #[arg(long, value_name = "FILE", help_heading = "Outputs")]
    pub png: Option<PathBuf>,
    /// How the PNG preview looks.
    #[command(flatten)]
    pub preview: Preview,
    /// A JSON report: method, error estimate, timings.
    #[command(flatten)]
    pub report: ReportOutput,
    /// What it may spend.
    #[command(flatten)]
    pub resources: Resources,
}

impl RelightArgs {
    /// The diffuse map to relight: `--albedo`, or else the mesh itself, whose base colour is
    /// read as a glTF's (`relight` refuses a mesh of another format without `--albedo`).
    pub fn albedo(&self) -> &Path {
        self.albedo.as_deref().unwrap_or(&self.mesh)
    }
}

/// Where the camera is and how it sees.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Camera")]
pub struct CameraArgs {
    /// Camera position X,Y,Z; without it the camera frames the mesh's bounding box.
    #[arg(long, value_name = "X,Y,Z", value_parser = values::triple, allow_hyphen_values = true)]
    pub eye: Option<glam::Vec3>,
    /// The point the camera looks at (default: the bounding box's centre).
    #[arg(long, value_name = "X,Y,Z", value_parser = values::triple, allow_hyphen_values = true)]
    pub target: Option<glam::Vec3>,
    /// The camera's up direction.
    #[arg(long, value_name = "X,Y,Z", default_value = "0,1,0", value_parser = values::triple, allow_hyphen_values = true)]
    pub up: glam::Vec3,
    /// Vertical field of view in degrees.
    #[arg(long, value_name = "DEG", default_value_t = 40.0, value_parser = values::fov, allow_negative_numbers = true)]
    pub fov: f32,
    /// Image size WxH (or N for a square); with --compare, the size of each panel.
    #[arg(long, default_value = "1024x1024", value_parser = values::size)]
    pub size: Size,
    /// Stratified sub-pixel samples per pixel.
    #[arg(long, default_value_t = 4, value_parser = values::spp)]
    pub spp: usize,
    /// What pixels that miss the mesh show: probe, black, a grey value, or R,G,B (linear).
    #[arg(long, default_value = "probe", value_parser = values::background, allow_hyphen_values = true)]
    pub background: Background,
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
    /// The diffuse map, relit under --probe; without it and --texture, a glTF's own base colour.
    #[arg(long, help_heading = "Texture")]
    pub albedo: Option<PathBuf>,
    /// A texture shown as it is, its lighting baked in (the paper's fig. 3(a)).
    #[arg(long, help_heading = "Texture")]
    pub texture: Option<PathBuf>,
    /// One texture page's diffuse map, PAGE=FILE, relit under --probe with the others: PAGE is
    /// a material (an OBJ's `usemtl`, a glTF material's name) or a UDIM tile (1001 to 1999).
    /// Repeat it for each page. A glTF whose materials each have a name and a texture, as
    /// `relume asset` writes them, is drawn page by page without it.
    #[arg(long, value_name = "PAGE=FILE", value_parser = values::page, help_heading = "Texture", conflicts_with_all = ["albedo", "texture", "material", "udim"])]
    pub page: Vec<Page>,
    /// Write the raw texture and the relit diffuse map side by side (needs both).
    #[arg(long, requires_all = ["albedo", "texture"], help_heading = "Texture")]
    pub compare: bool,
    /// The lighting, which also forms the background.
    #[command(flatten)]
    pub lighting: Lighting,
    /// Self-shadowing under the new probe (with --albedo).
    #[command(flatten)]
    pub visibility: VisibilityOption,
    /// The light the mesh throws on itself (with --albedo).
    #[command(flatten)]
    pub bounces: BouncesOption,
    /// Input image rules.
    #[command(flatten)]
    pub images: ImageInput,
    /// The camera.
    #[command(flatten)]
    pub camera: CameraArgs,
    /// How the PNG looks.
    #[command(flatten)]
    pub preview: Preview,
    /// The view, tone-mapped and sRGB-encoded: .png.
    #[arg(short = 'o', long = "output", help_heading = "Outputs")]
    pub output: PathBuf,
    /// Also the linear view, for comparisons: .exr.
    #[arg(long, value_name = "FILE", help_heading = "Outputs")]
    pub exr: Option<PathBuf>,
    /// EXR sample type of --exr. Default float.
    #[arg(long, value_enum, help_heading = "Outputs")]
    pub pixel_type: Option<PixelTypeArg>,
    /// Also N frames orbiting the up axis through the target, as NAME_000.png … and NAME.gif.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=3600), help_heading = "Outputs")]
    pub turntable: Option<u16>,
    /// A JSON report: camera, method, timings.
    #[command(flatten)]
    pub report: ReportOutput,
    /// What it may spend.
    #[command(flatten)]
    pub resources: Resources,
}

impl RenderArgs {
    /// The diffuse map to relight: `--albedo`, or, with neither it nor `--texture`, a glTF
    /// mesh's own base colour, which glTF defines as the diffuse albedo of a dielectric.
    pub fn albedo(&self) -> Option<&Path> {
        let gltf = crate::inputs::mesh_format(&self.mesh) == Some(crate::inputs::MeshFormat::Gltf);
        match (&self.albedo, &self.texture) {
            (Some(albedo), _) => Some(albedo),
            (None, None) if gltf => Some(&self.mesh),
            _ => None,
        }
    }
}
