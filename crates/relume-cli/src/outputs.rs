//! The outputs of a run, planned before any work and written all or nothing.
//!
//! [`Outputs::plan`] knows every path a run will write before it reads an input: it refuses a
//! duplicate, an unknown extension, an input, and a folder that does not exist or is not
//! writable; it removes stale temporary files of dead runs beside the outputs; and it takes an
//! advisory lock on each output, so that a second run on the same outputs refuses, naming the
//! first. Every write goes to a temporary file; [`Outputs::commit`] renames them all once all
//! are written, and anything else — an error, a dropped set, Ctrl-C — removes them. A symlink
//! is written at its target, and a device or FIFO (`/dev/null`, `/dev/stdout`) is written
//! into after the files, since a rename would replace the node itself.
//!
//! A crash (a power cut, SIGKILL) between two renames can leave some outputs new and some old;
//! nothing else can, and the next run removes the temporary files the crash left.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result, bail};
use relume_probe::HdrImage;
use relume_probe::io::{self, Destination, WriteOptions};

/// Temporary files and lock files of runs in flight in this process, for the signal handler.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// What an output is, which decides what its name must be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// An image whose extension picks its format: .exr, .hdr, .pfm or .png.
    Image,
    /// An image that is the run's light itself (a merged bracket or probe): .exr, .hdr or .pfm,
    /// since a .png preview would clip it to 8 bits and leave nothing to relight with.
    Hdr,
    /// Any other file, written as the command encodes it: a JSON report, a GIF, an OBJ.
    Other,
}

/// One planned output.
struct Planned {
    /// The path the user named, which messages name.
    path: PathBuf,
    destination: Destination,
    temp: PathBuf,
}

/// The planned outputs of a run, their locks, and what has been staged.
pub struct Outputs {
    planned: Vec<Planned>,
    locks: Vec<(File, PathBuf)>,
    /// Folders this plan created, removed again if the run writes nothing.
    created: Vec<PathBuf>,
    staged: Mutex<Vec<usize>>,
}

/// A path made absolute through its folder, so that `./a.exr` and `a.exr` compare equal; a file
/// that exists is resolved whole, so that a symlink names its target. An output renamed over a
/// symlinked input's target would replace the input.
fn canonical(p: &Path) -> Option<PathBuf> {
    if let Ok(resolved) = p.canonicalize() {
        return Some(resolved);
    }
    let parent = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
        _ => std::env::current_dir().ok()?,
    };
    Some(parent.join(p.file_name()?))
}

/// The output of one texture page: `path` with `_PAGE` after its stem (`albedo.exr` and page
/// `skin` give `albedo_skin.exr`), characters a file name should not hold replaced by `_`.
pub fn page_path(path: &Path, page: &str) -> PathBuf {
    let safe: String =
        page.chars().map(|c| if c.is_alphanumeric() || matches!(c, '-' | '.') { c } else { '_' }).collect();
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}_{safe}.{}", ext.to_string_lossy()),
        None => format!("{stem}_{safe}"),
    };
    path.with_file_name(name)
}

/// Whether `path` is a Unix socket, which cannot be opened to write into.
#[cfg(unix)]
fn is_socket(path: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::metadata(path).is_ok_and(|m| m.file_type().is_socket())
}

#[cfg(not(unix))]
fn is_socket(_: &Path) -> bool {
    false
}

/// The folder a path is in.
fn folder(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Removes every temporary file, lock and created folder this process has in flight, then
/// exits with `status`: what Ctrl-C and SIGTERM do. It holds the list to the end, so that no
/// other thread can start a temporary file or a commit after the removal.
pub fn abandon(status: i32) -> ! {
    let mut files = IN_FLIGHT.lock().unwrap_or_else(|p| p.into_inner());
    // Newest first: files before the folders that hold them.
    for f in files.drain(..).rev() {
        if std::fs::remove_file(&f).is_err() {
            let _ = std::fs::remove_dir(&f);
        }
    }
    say!("relume: interrupted; this run's temporary files are removed");
    std::process::exit(status)
}

fn in_flight() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    IN_FLIGHT.lock().unwrap_or_else(|p| p.into_inner())
}

fn track(path: &Path) {
    in_flight().push(path.to_path_buf());
}

fn untrack(path: &Path) {
    in_flight().retain(|p| p != path);
}

/// Whether process `pid` is alive, where the system says (Linux's /proc); elsewhere every
/// process is taken to be alive, so nothing of another run is ever removed.
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

/// Removes temporary files of `output` left by processes that no longer run.
fn remove_stale(output: &Path) {
    let Some(name) = output.file_name().map(|n| n.to_string_lossy().into_owned()) else { return };
    let Ok(entries) = std::fs::read_dir(folder(output)) else { return };
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        if io::temp_owner(&file, &name).is_some_and(|pid| pid != std::process::id() && !alive(pid)) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Checks that `path`'s folder exists and is writable, by creating and removing a file there.
fn check_folder(path: &Path) -> Result<()> {
    let dir = folder(path);
    if !dir.is_dir() {
        bail!("{}: the folder {} does not exist", path.display(), dir.display());
    }
    let probe = io::temp_path(path)?;
    File::create(&probe).with_context(|| format!("{}: cannot write in {}", path.display(), dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Whether the open `file` is still the file at `path`: a run that finishes removes its lock
/// file, and a lock taken on the removed file guards nothing.
#[cfg(unix)]
fn still_at(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn still_at(_: &File, path: &Path) -> bool {
    path.exists()
}

/// Takes the advisory lock of `path`: a `.NAME.lock` file beside it holding this process's id.
fn lock(path: &Path) -> Result<(File, PathBuf)> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let lock_path = folder(path).join(format!(".{}.lock", io::temp_stem(&name)));
    loop {
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .with_context(|| format!("{}: cannot create its lock file", path.display()))?;
        if file.try_lock().is_err() {
            let other = std::fs::read_to_string(&lock_path).unwrap_or_default();
            let other = other.trim();
            bail!(
                "{}: another relume (process {}) is writing this output; wait for it or choose another path",
                path.display(),
                if other.is_empty() { "unknown" } else { other }
            );
        }
        if !still_at(&file, &lock_path) {
            continue;
        }
        file.set_len(0)?;
        write!(file, "{}", std::process::id())?;
        track(&lock_path);
        return Ok((file, lock_path));
    }
}

/// Whether `path` names a binary glTF file, the only form the asset is written in.
pub fn is_glb(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("glb"))
}

impl Outputs {
    /// Plans the files `outputs` (path and kind) of a run that reads `inputs`.
    pub fn plan(outputs: &[(&Path, Kind)], inputs: &[PathBuf]) -> Result<Outputs> {
        Outputs::plan_in(outputs, inputs, &[])
    }

    /// As [`Outputs::plan`], for outputs inside `folders`, each created in turn if missing
    /// (the first one's parent must exist): the folder a command such as `raster -o DIR` names.
    pub fn plan_in(outputs: &[(&Path, Kind)], inputs: &[PathBuf], folders: &[&Path]) -> Result<Outputs> {
        // Built first and filled in, so that a refusal half-way drops it: its locks and any
        // folder it created go again.
        let mut plan = Outputs {
            planned: Vec::new(),
            locks: Vec::new(),
            created: Vec::new(),
            staged: Mutex::new(Vec::new()),
        };
        for dir in folders.iter().filter(|d| !d.is_dir()) {
            if dir.exists() {
                bail!(
                    "{}: is a file, not a folder for the outputs; name a new or existing folder",
                    dir.display()
                );
            }
            // A new folder named like an image is a file name given to a command that writes
            // several: `raster -o normal.exr` would make a folder called normal.exr.
            if let Some(ext) = file_like(dir) {
                bail!(
                    "{}: the outputs are several files in a folder, and a .{ext} name is a file's; name a folder",
                    dir.display()
                );
            }
            std::fs::create_dir(dir)
                .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
            track(dir);
            plan.created.push(dir.to_path_buf());
        }
        plan.check(outputs, inputs)?;
        // In path order, so that two runs on overlapping sets meet at the same first lock. A
        // stream takes none: its folder (/dev) is not one to write lock files in.
        let mut order: Vec<PathBuf> = plan
            .planned
            .iter()
            .filter_map(|p| match &p.destination {
                Destination::File(target) => Some(target.clone()),
                Destination::Stream => None,
            })
            .collect();
        order.sort();
        for path in order {
            let taken = lock(&path)?;
            plan.locks.push(taken);
        }
        Ok(plan)
    }

    /// Checks each output's name, folder and difference from the inputs and the others.
    fn check(&mut self, outputs: &[(&Path, Kind)], inputs: &[PathBuf]) -> Result<()> {
        let inputs: Vec<Option<PathBuf>> = inputs.iter().map(|p| canonical(p)).collect();
        let mut seen: Vec<PathBuf> = Vec::new();
        for &(path, kind) in outputs {
            if path.is_dir() {
                bail!("{}: is a folder; name a file in it", path.display());
            }
            let format =
                matches!(kind, Kind::Image | Kind::Hdr).then(|| io::output_format(path)).transpose()?;
            if kind == Kind::Hdr && format == Some(io::Format::Png) {
                bail!(
                    "{}: this output is HDR, which a .png would clip to 8 bits; write .exr, .hdr or .pfm",
                    path.display()
                );
            }
            if is_socket(path) {
                bail!(
                    "{}: is a socket, which takes no file; name a file, a device or a FIFO",
                    path.display()
                );
            }
            let destination = Destination::of(path);
            if let Destination::File(target) = &destination {
                check_folder(target)?;
                remove_stale(target);
            }
            let canon = canonical(path).unwrap_or_else(|| path.to_path_buf());
            if inputs.contains(&Some(canon.clone())) {
                bail!("{}: the output would overwrite an input; choose another output path", path.display());
            }
            if seen.contains(&canon) {
                bail!(
                    "{}: two outputs of this run are the same file; give each its own path",
                    path.display()
                );
            }
            seen.push(canon);
            let temp = destination.temp_path(path)?;
            self.planned.push(Planned { path: path.to_path_buf(), destination, temp });
        }
        Ok(())
    }

    /// The planned output at `path`.
    fn index(&self, path: &Path) -> Result<usize> {
        self.planned
            .iter()
            .position(|p| p.path == path)
            .with_context(|| format!("{}: not a planned output of this run", path.display()))
    }

    /// Writes the planned output `path` with `write` into its temporary file.
    pub fn write_with(
        &self,
        path: &Path,
        write: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
    ) -> Result<()> {
        let k = self.index(path)?;
        let temp = &self.planned[k].temp;
        let file = {
            // Created under the in-flight list's lock, so that an interrupt removes it.
            let mut flight = in_flight();
            let file = File::create(temp).with_context(|| format!("{}: cannot write", path.display()))?;
            flight.push(temp.clone());
            file
        };
        self.staged.lock().unwrap_or_else(|p| p.into_inner()).push(k);
        let mut out = BufWriter::new(file);
        write(&mut out)?;
        out.flush().with_context(|| format!("{}: cannot write", path.display()))?;
        out.get_ref().sync_all().with_context(|| format!("{}: cannot write", path.display()))?;
        Ok(())
    }

    /// Writes an image to the planned output `path`.
    pub fn write_image(&self, path: &Path, image: &HdrImage, options: &WriteOptions) -> Result<()> {
        self.write_with(path, |out| Ok(io::encode_image(path, image, options, out)?))
    }

    /// Writes the relightable asset to the planned output `path` as binary glTF: each part's
    /// mesh with a material of the part's name, whose base-colour texture is the part's
    /// albedo, clamped to [0, 1] in an sRGB PNG.
    pub fn write_asset(&self, path: &Path, parts: &[(&str, &relume_raster::Mesh, &HdrImage)]) -> Result<()> {
        let mut pngs = Vec::new();
        for (_, _, albedo) in parts {
            let mut png = std::io::Cursor::new(Vec::new());
            let shown = io::preview(albedo, 0.0, relume_probe::color::Tonemap::Clamp);
            io::ldr::encode_png(&shown, &mut png)
                .map_err(|e| anyhow::anyhow!("{}: cannot encode the albedo: {e}", path.display()))?;
            pngs.push(png.into_inner());
        }
        let encoded: Vec<relume_raster::AssetPart> = parts
            .iter()
            .zip(&pngs)
            .map(|((name, mesh, _), png)| relume_raster::AssetPart { name, mesh, png })
            .collect();
        let what = path.display().to_string();
        self.write_with(path, |out| Ok(relume_raster::encode_glb(&encoded, &what, out)?))
    }

    /// Writes `value` as pretty JSON to the planned output `path`.
    pub fn write_json(&self, path: &Path, value: &impl serde::Serialize) -> Result<()> {
        let text = serde_json::to_string_pretty(value)?;
        self.write_with(path, |out| {
            out.write_all(text.as_bytes()).with_context(|| format!("{}: cannot write", path.display()))
        })
    }

    /// Renames every staged file into place, then writes every staged stream. Outputs planned
    /// but never written are not created.
    pub fn commit(self) -> Result<()> {
        let mut staged = self.staged.lock().unwrap_or_else(|p| p.into_inner());
        let deliver = |p: &Planned| {
            p.destination
                .deliver(&p.temp, &p.path)
                .with_context(|| format!("{}: cannot write", p.path.display()))
        };
        // The renames hold the in-flight list, so that an interrupt waits for the whole set.
        // Each output leaves the staged list once delivered; what a failure leaves there, the
        // drop removes.
        let mut flight = in_flight();
        let mut at = 0;
        while let Some(&k) = staged.get(at) {
            let p = &self.planned[k];
            if p.destination == Destination::Stream {
                at += 1;
                continue;
            }
            deliver(p)?;
            flight.retain(|f| f != &p.temp);
            staged.remove(at);
        }
        drop(flight);
        // Streams last, like what a run prints, and without the in-flight list: opening a FIFO
        // waits for its reader, and an interrupt meanwhile must still remove the temporary
        // files. A stream whose reader has gone leaves the files written.
        while let Some(&k) = staged.first() {
            deliver(&self.planned[k])?;
            untrack(&self.planned[k].temp);
            staged.remove(0);
        }
        Ok(())
    }
}

impl Drop for Outputs {
    /// Removes what was staged and not committed, the locks, and folders left empty.
    fn drop(&mut self) {
        for &k in self.staged.get_mut().unwrap_or_else(|p| p.into_inner()).iter() {
            let _ = std::fs::remove_file(&self.planned[k].temp);
            untrack(&self.planned[k].temp);
        }
        for (file, path) in self.locks.drain(..) {
            let _ = std::fs::remove_file(&path);
            untrack(&path);
            drop(file);
        }
        // Innermost first; a folder that now holds outputs is not empty and stays.
        for dir in self.created.iter().rev() {
            let _ = std::fs::remove_dir(dir);
            untrack(dir);
        }
    }
}

/// The extension of `path` when it is one of the files relume writes or reads.
fn file_like(path: &Path) -> Option<String> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    matches!(
        ext.as_str(),
        "exr" | "hdr" | "pfm" | "png" | "jpg" | "jpeg" | "tif" | "tiff" | "json" | "obj" | "gltf" | "glb"
    )
    .then_some(ext)
}

/// Warnings for output flags typed for a run whose image outputs, `images`, include no file
/// they shape: a preview's exposure and tone curve shape PNG files, the sample type EXR files.
/// A typed flag was meant to change something; in silence it changed nothing.
pub fn unused_output_flags(
    images: &[&Path],
    preview: Option<&crate::args::Preview>,
    pixel_type: Option<crate::args::PixelTypeArg>,
) -> Vec<String> {
    let writes = |format: io::Format| images.iter().any(|p| io::Format::from_extension(p) == Some(format));
    let named: Vec<String> = images.iter().map(|p| p.display().to_string()).collect();
    let written = if named.is_empty() { "no image".to_string() } else { named.join(", ") };
    let mut warnings = Vec::new();
    let typed: Vec<&str> = preview
        .map(|p| [(p.exposure.is_some(), "--exposure"), (p.tonemap.is_some(), "--tonemap")])
        .into_iter()
        .flatten()
        .filter_map(|(typed, flag)| typed.then_some(flag))
        .collect();
    if let Some(flags) = crate::report::flags_are(&typed).filter(|_| !writes(io::Format::Png)) {
        let shapes = if typed.len() == 1 { "it shapes" } else { "they shape" };
        warnings.push(format!("{flags} not used: {shapes} PNG previews only, and this run writes {written}"));
    }
    if pixel_type.is_some() && !writes(io::Format::Exr) {
        warnings.push(format!(
            "--pixel-type is not used: it sets an EXR's samples, and this run writes {written}"
        ));
    }
    warnings
}
