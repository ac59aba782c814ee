//! The typed error of every relume library: what was being read or built, a kind callers
//! match on, and the facts in words. The prefilter, raster, albedo and render crates return
//! this same type (re-exported as their `Error`), so `?` crosses crates without wrapping.
//! Messages state facts only; advice about a program's options is the caller's.

use std::path::Path;

/// What went wrong, for callers and tests to match on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// Malformed input: corrupt data, an impossible header value, a bad parameter.
    Invalid,
    /// The data ends before its header says it should.
    Truncated,
    /// More pixels than the caller's limit; refused before any pixel was allocated.
    TooLarge,
    /// NaN or infinite pixels, or negative ones where the caller refuses them.
    BadPixels,
    /// The mapping cannot be told from the image's shape: a square is a mirror ball or an
    /// angular map, and some shapes fit no mapping.
    UnknownMapping,
    /// The image's shape fits no mapping, or not the one asked for.
    WrongShape,
    /// Well-formed input using a feature this crate (or this build of it) does not handle.
    NotSupported,
    /// The operating system refused a read or write.
    Io(std::io::ErrorKind),

    // Prefiltering.
    /// A method parameter out of its range; `what` names the parameter (`order`, `samples`,
    /// `level`, `face`, `tolerance`, `validation`).
    InvalidParameter,

    // Meshes and rasterisation.
    /// The mesh has no texture coordinates at all.
    NoUvs,
    /// Texture coordinates outside [0, 1] where the caller refuses them.
    UvOutOfRange,
    /// The file's normals were asked for, and it has none.
    NoNormals,
    /// More triangles than the caller's limit.
    TooManyTriangles,
    /// The picked parts of a mesh use more than one texture, or tint one by more than one
    /// factor, where one texture serves the whole mesh.
    SeveralTextures,

    // Solving and rendering.
    /// An input image or mask is not the texture's size.
    SizeMismatch,
    /// An option out of its range (an irradiance floor, a reference albedo, a film size).
    InvalidOption,
    /// A reference mask covers no valid texel, or the albedo under it is black.
    NoReference,
    /// A camera that cannot see: eye on the target, up along the view, a field of view outside
    /// (0°, 180°), non-finite values.
    BadCamera,
    /// The camera is inside the mesh.
    CameraInside,

    // Capture.
    /// What was looked for is not in the input, or not unambiguously: no mirror ball in a
    /// photo, or two.
    NotFound,
    /// The input does not determine what is solved from it: a bracket with too few flat
    /// patches, or too little overlap between its exposures, to recover the camera's response.
    Underdetermined,
}

/// Every failure of this crate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    what: String,
    kind: ErrorKind,
    detail: String,
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An error of `kind` about `what` (a file path or a description of the input).
    pub fn new(what: impl std::fmt::Display, kind: ErrorKind, detail: impl Into<String>) -> Self {
        Error { what: what.to_string(), kind, detail: detail.into() }
    }

    /// An [`ErrorKind::Invalid`] error.
    pub fn invalid(what: impl std::fmt::Display, detail: impl Into<String>) -> Self {
        Error::new(what, ErrorKind::Invalid, detail)
    }

    /// An [`ErrorKind::NotSupported`] error.
    pub fn not_supported(what: impl std::fmt::Display, detail: impl Into<String>) -> Self {
        Error::new(what, ErrorKind::NotSupported, detail)
    }

    /// An [`ErrorKind::InvalidParameter`] error about `parameter`.
    pub fn parameter(parameter: &str, detail: impl Into<String>) -> Self {
        Error::new(parameter, ErrorKind::InvalidParameter, detail)
    }

    /// An [`ErrorKind::Io`] error on `path`; the OS message is kept once.
    pub fn io(path: &Path, source: &std::io::Error) -> Self {
        Error::new(path.display(), ErrorKind::Io(source.kind()), source.to_string())
    }

    /// A [`ErrorKind::TooLarge`] error for a `width × height` image over `limit` pixels.
    pub fn too_large(what: impl std::fmt::Display, width: u64, height: u64, limit: u64) -> Self {
        Error::new(
            what,
            ErrorKind::TooLarge,
            format!("{width}x{height} is more than the limit of {limit} pixels"),
        )
    }

    /// What was being read or built: a file path or a description.
    pub fn what(&self) -> &str {
        &self.what
    }

    /// The kind, to match on.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The facts, without `what`.
    pub fn detail(&self) -> &str {
        &self.detail
    }

    /// The same error about another `what`, such as the file an in-memory step was reading.
    pub fn about(self, what: impl std::fmt::Display) -> Self {
        Error { what: what.to_string(), ..self }
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.kind {
            ErrorKind::NotSupported => write!(f, "{}: not supported: {}", self.what, self.detail),
            // The detail names the parameter already.
            ErrorKind::InvalidParameter => write!(f, "{}", self.detail),
            _ => write!(f, "{}: {}", self.what, self.detail),
        }
    }
}

impl std::error::Error for Error {}
