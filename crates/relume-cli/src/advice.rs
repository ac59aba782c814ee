//! Advice about flags, from the kinds of library errors. The libraries state facts; only here
//! do those facts become a hint about which option of this program changes the outcome.

use relume_probe::ErrorKind;

/// A hint for the first library error in `e`'s chain whose kind has one.
pub fn for_error(e: &anyhow::Error) -> Option<&'static str> {
    e.chain().find_map(|cause| cause.downcast_ref::<relume_probe::Error>().and_then(|e| hint(e.kind())))
}

/// The flag that changes the outcome of an error of `kind`, where one does.
fn hint(kind: ErrorKind) -> Option<&'static str> {
    match kind {
        ErrorKind::TooLarge => Some("--max-pixels raises the limit"),
        ErrorKind::BadPixels => Some("--sanitize sets them to 0"),
        ErrorKind::UnknownMapping => Some("give --mapping (mirrorball or angular for a square ball photo)"),
        ErrorKind::UvOutOfRange => Some("--uv-outside wrap (the default) wraps them, clip keeps [0, 1]"),
        ErrorKind::TooManyTriangles => Some("--max-triangles raises the limit"),
        ErrorKind::SeveralTextures => Some("--material NAME or --object NAME picks the part of one"),
        ErrorKind::NoNormals => Some("--normals smooth or --normals flat computes them"),
        ErrorKind::CameraInside => Some("move --eye outside the mesh"),
        ErrorKind::BadCamera => Some("check --eye, --target, --up and --fov"),
        ErrorKind::NotFound => Some("give the ball's square with --ball-crop X,Y,W,H"),
        ErrorKind::Underdetermined => {
            Some("give --response srgb (most cameras' JPEGs), or a response saved with --save-response")
        }
        _ => None,
    }
}
