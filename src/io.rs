//! Atomic output: every file and folder the crates write appears whole or not at all.
//!
//! A file is written to a temporary name in its own folder, synced and renamed over the
//! target ([`write_atomic`]); a folder is built under a temporary name and swapped into place
//! ([`replace_dir`]). Renames within one folder are atomic on the platforms we support, so a
//! reader (the asset server watching a folder, a second run) never sees half an output.
//!
//! # Interruption
//! Every temporary this module creates is registered while it exists, and the process has
//! one cancel flag ([`request_cancel`]). A program that handles SIGINT / SIGTERM (the
//! `roadmap` tool does) sets the flag; writers that check it between outputs (the image-set
//! writer) stop with a "cancelled" error and remove their partial folder as they unwind. When
//! no such writer is running, the handler calls [`remove_temporaries_for_exit`] and exits at
//! once. Temporaries left by a process that was killed outright (SIGKILL, power loss) are
//! removed by the next write to the same place once their process is gone
//! ([`remove_stale_temporaries`]).

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};

static CANCEL: AtomicBool = AtomicBool::new(false);
static COOPERATIVE: AtomicUsize = AtomicUsize::new(0);
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn temporaries() -> MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner())
}

/// Asks every cancellable writer of this process to stop (called from a signal handler).
pub fn request_cancel() {
    CANCEL.store(true, Ordering::SeqCst);
}

/// Whether [`request_cancel`] was called in this process.
pub fn cancel_requested() -> bool {
    CANCEL.load(Ordering::SeqCst)
}

/// A cancel flag a writer checks between outputs: the process's flag ([`request_cancel`])
/// by default, or a private one (tests, embedders that cancel one job of many).
#[derive(Debug, Clone, Default)]
pub struct Cancel(Option<std::sync::Arc<AtomicBool>>);

impl Cancel {
    /// The process-wide flag set by [`request_cancel`].
    pub fn process() -> Cancel {
        Cancel(None)
    }

    /// A private flag, set only by [`Cancel::cancel`] on this value or a clone of it.
    pub fn private() -> Cancel {
        Cancel(Some(std::sync::Arc::new(AtomicBool::new(false))))
    }

    /// Sets the flag (the process's flag for [`Cancel::process`]).
    pub fn cancel(&self) {
        match &self.0 {
            Some(f) => f.store(true, Ordering::SeqCst),
            None => request_cancel(),
        }
    }

    /// Whether the flag is set.
    pub fn is_cancelled(&self) -> bool {
        match &self.0 {
            Some(f) => f.load(Ordering::SeqCst),
            None => cancel_requested(),
        }
    }
}

/// Marks a writer that checks the process's cancel flag as running (while the guard lives):
/// a signal handler then lets it stop by itself instead of exiting at once
/// ([`cooperative_writers`]).
#[derive(Debug)]
pub struct CooperativeGuard(());

impl CooperativeGuard {
    /// Registers one cooperative writer until the guard is dropped.
    pub fn new() -> CooperativeGuard {
        COOPERATIVE.fetch_add(1, Ordering::SeqCst);
        CooperativeGuard(())
    }
}

impl Default for CooperativeGuard {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for CooperativeGuard {
    fn drop(&mut self) {
        COOPERATIVE.fetch_sub(1, Ordering::SeqCst);
    }
}

/// How many writers that stop by themselves on [`request_cancel`] are running now.
pub fn cooperative_writers() -> usize {
    COOPERATIVE.load(Ordering::SeqCst)
}

/// Registers a temporary path (file or folder) of this process until the returned guard is
/// dropped; [`remove_temporaries_for_exit`] removes every registered one.
#[derive(Debug)]
pub struct TemporaryGuard(PathBuf);

impl TemporaryGuard {
    /// Registers `path`.
    pub fn register(path: &Path) -> TemporaryGuard {
        temporaries().push(path.to_path_buf());
        TemporaryGuard(path.to_path_buf())
    }
}

impl Drop for TemporaryGuard {
    fn drop(&mut self) {
        let mut t = temporaries();
        if let Some(i) = t.iter().rposition(|p| *p == self.0) {
            t.swap_remove(i);
        }
    }
}

/// For a signal handler about to exit the process: removes every registered temporary file
/// and folder, and keeps the registry locked so no write of this module can create or rename
/// one afterwards (they block until the process exits). Returns how many were removed.
pub fn remove_temporaries_for_exit() -> usize {
    let guard = temporaries();
    let mut removed = 0;
    for p in guard.iter() {
        let ok = match fs::symlink_metadata(p) {
            Ok(m) if m.is_dir() => fs::remove_dir_all(p).is_ok(),
            Ok(_) => fs::remove_file(p).is_ok(),
            Err(_) => false,
        };
        removed += usize::from(ok);
    }
    // Never unlocked: the process is exiting.
    std::mem::forget(guard);
    removed
}

/// Whether process `pid` is running. Unknown (not Linux): assumed running, so nothing of it
/// is ever removed.
pub fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// The pid in `name` when it is `<prefix><pid><suffix>`.
fn pid_in(name: &str, prefix: &str, suffix: &str) -> Option<u32> {
    let digits = name.strip_prefix(prefix)?.strip_suffix(suffix)?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// Removes the temporaries that writes of `target` (a file or a folder) by processes that are
/// gone left beside it: `.<name>.<pid>.tmp` ([`write_atomic`]) and `<name>.partial-<pid>`
/// (the image-set writer). A `<name>.old-<pid>` left by an interrupted [`replace_dir`] is put
/// back when `target` is missing, else removed. Returns the paths removed (or restored).
/// Best effort: a path that cannot be read or removed is skipped.
pub fn remove_stale_temporaries(target: &Path) -> Vec<PathBuf> {
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let Some(name) = target.file_name().and_then(|n| n.to_str()) else {
        return Vec::new();
    };
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let (tmp_prefix, partial, old) = (
        format!(".{name}."),
        format!("{name}.partial-"),
        format!("{name}.old-"),
    );
    let mut done = Vec::new();
    for e in entries.flatten() {
        let Ok(entry_name) = e.file_name().into_string() else {
            continue;
        };
        let path = e.path();
        let dead = |pid: Option<u32>| pid.is_some_and(|p| !process_alive(p));
        if dead(pid_in(&entry_name, &tmp_prefix, ".tmp")) {
            if fs::remove_file(&path).is_ok() {
                done.push(path);
            }
        } else if dead(pid_in(&entry_name, &partial, "")) {
            if fs::remove_dir_all(&path).is_ok() {
                done.push(path);
            }
        } else if dead(pid_in(&entry_name, &old, "")) {
            let ok = if fs::symlink_metadata(target).is_err() {
                fs::rename(&path, target).is_ok()
            } else if path.is_dir() {
                fs::remove_dir_all(&path).is_ok()
            } else {
                fs::remove_file(&path).is_ok()
            };
            if ok {
                done.push(path);
            }
        }
    }
    done
}

use image::{ExtendedColorType, ImageEncoder, RgbImage};

/// Writes `bytes` to `path` atomically (temporary file in the same folder, fsync, rename).
/// The temporary file is removed when a step fails.
///
/// # Errors
/// The I/O error of the failing step (the caller names the file).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let file_name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{file_name}.{}.tmp", std::process::id()));
    remove_stale_temporaries(path);
    let result = (|| {
        // Registered and created, then renamed and deregistered, under the registry's lock:
        // a signal handler's cleanup ([`remove_temporaries_for_exit`]) never races either.
        let mut f = {
            let mut t = temporaries();
            let f = fs::File::create(&tmp)?;
            t.push(tmp.clone());
            f
        };
        let written = f.write_all(bytes).and_then(|()| f.sync_all());
        let mut t = temporaries();
        let r = written.and_then(|()| fs::rename(&tmp, path));
        if r.is_err() {
            let _ = fs::remove_file(&tmp);
        }
        if let Some(i) = t.iter().rposition(|p| *p == tmp) {
            t.swap_remove(i);
        }
        r
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// The PNG bytes of `img` with the encoder's default settings (deterministic: same pixels,
/// same bytes).
///
/// # Errors
/// The encoder's error.
pub fn png_bytes(img: &RgbImage) -> Result<Vec<u8>, image::ImageError> {
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf).write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        ExtendedColorType::Rgb8,
    )?;
    Ok(buf)
}

/// Encodes `img` as PNG ([`png_bytes`]) and writes it to `path` atomically.
///
/// # Errors
/// An encoding error as [`io::ErrorKind::Other`], or the write's I/O error.
pub fn write_png_atomic(path: &Path, img: &RgbImage) -> io::Result<()> {
    let bytes = png_bytes(img).map_err(io::Error::other)?;
    write_atomic(path, &bytes)
}

/// Why [`replace_dir`] failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum ReplaceDirError {
    /// The target exists, is not an empty folder, and `overwrite` was not set.
    Exists(PathBuf),
    /// The target exists and is a file (or another non-folder): a folder never replaces it.
    NotAFolder(PathBuf),
    /// A file-system step failed.
    Io {
        /// The step ("read", "move aside", "rename into place", ...).
        what: &'static str,
        /// The path involved.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
}

/// Renames the folder `staged` to `target`. An empty `target` folder is replaced; a
/// non-empty one only with `overwrite`: it is moved aside first and removed after the rename
/// succeeds (and put back when the rename fails, so nothing is lost).
///
/// # Errors
/// [`ReplaceDirError`] naming the step and path.
pub fn replace_dir(staged: &Path, target: &Path, overwrite: bool) -> Result<(), ReplaceDirError> {
    let io_err = |what: &'static str, path: &Path| {
        let path = path.to_path_buf();
        move |source| ReplaceDirError::Io { what, path, source }
    };
    let mut aside = None;
    if fs::symlink_metadata(target).is_ok_and(|m| !m.is_dir()) && !target.is_dir() {
        return Err(ReplaceDirError::NotAFolder(target.to_path_buf()));
    }
    if target.exists() {
        let empty_dir = target.is_dir()
            && fs::read_dir(target)
                .map_err(io_err("read", target))?
                .next()
                .is_none();
        if empty_dir {
            fs::remove_dir(target).map_err(io_err("remove empty folder", target))?;
        } else if overwrite {
            let mut name = target.file_name().unwrap_or_default().to_os_string();
            name.push(format!(".old-{}", std::process::id()));
            let old = target.with_file_name(name);
            fs::rename(target, &old).map_err(io_err("move aside", target))?;
            aside = Some(old);
        } else {
            return Err(ReplaceDirError::Exists(target.to_path_buf()));
        }
    }
    if let Err(e) = fs::rename(staged, target) {
        if let Some(old) = &aside {
            // Put the previous folder back so the user loses nothing.
            let _ = fs::rename(old, target);
        }
        return Err(ReplaceDirError::Io {
            what: "rename into place",
            path: staged.to_path_buf(),
            source: e,
        });
    }
    if let Some(old) = aside {
        fs::remove_dir_all(&old).map_err(io_err("remove the replaced set", &old))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn write_atomic_replaces_whole_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second, longer").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second, longer");
        assert_eq!(names(dir.path()), ["a.txt"]);
        // A missing folder fails and leaves nothing behind.
        let e = write_atomic(&dir.path().join("no/such/b.txt"), b"x").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotFound);
        assert_eq!(names(dir.path()), ["a.txt"]);
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed_or_restored() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.ron");
        // 4194304 is above Linux's largest pid: never alive. Our own pid is alive.
        let dead = dir.path().join(".r.ron.4194304.tmp");
        let ours = dir
            .path()
            .join(format!(".r.ron.{}.tmp.keep", std::process::id()));
        let other = dir.path().join(".q.ron.4194304.tmp");
        for f in [&dead, &ours, &other] {
            fs::write(f, "x").unwrap();
        }
        write_atomic(&p, b"new").unwrap();
        assert!(!dead.exists() && ours.exists() && other.exists());
        // An interrupted folder swap: the old folder is put back when the target is missing.
        let set = dir.path().join("set");
        let old = dir.path().join("set.old-4194304");
        fs::create_dir(&old).unwrap();
        fs::write(old.join("a"), "kept").unwrap();
        let done = remove_stale_temporaries(&set);
        assert_eq!(done, std::slice::from_ref(&old));
        assert_eq!(fs::read(set.join("a")).unwrap(), b"kept");
        assert!(!old.exists());
        // Not a temporary name: never touched.
        assert_eq!(pid_in("set.partial-12x", "set.partial-", ""), None);
        assert_eq!(pid_in("set.partial-", "set.partial-", ""), None);
    }

    #[test]
    fn replace_dir_never_replaces_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let (staged, target) = (dir.path().join("new"), dir.path().join("f"));
        fs::create_dir(&staged).unwrap();
        fs::write(&target, "mine").unwrap();
        assert!(matches!(
            replace_dir(&staged, &target, true),
            Err(ReplaceDirError::NotAFolder(_))
        ));
        assert_eq!(fs::read(&target).unwrap(), b"mine");
        assert_eq!(names(dir.path()), ["f", "new"]);
    }

    #[test]
    fn png_round_trips_and_is_deterministic() {
        let img = RgbImage::from_fn(7, 5, |x, y| image::Rgb([x as u8 * 30, y as u8 * 40, 9]));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("i.png");
        write_png_atomic(&p, &img).unwrap();
        assert_eq!(image::open(&p).unwrap().to_rgb8(), img);
        assert_eq!(fs::read(&p).unwrap(), png_bytes(&img).unwrap());
    }

    #[test]
    fn replace_dir_refuses_then_overwrites_a_non_empty_target() {
        let dir = tempfile::tempdir().unwrap();
        let (staged, target) = (dir.path().join("new"), dir.path().join("set"));
        fs::create_dir(&staged).unwrap();
        fs::write(staged.join("n"), "new").unwrap();
        fs::create_dir(&target).unwrap();
        fs::write(target.join("o"), "old").unwrap();
        match replace_dir(&staged, &target, false) {
            Err(ReplaceDirError::Exists(p)) => assert_eq!(p, target),
            other => panic!("{other:?}"),
        }
        assert_eq!(names(&target), ["o"]);
        replace_dir(&staged, &target, true).unwrap();
        assert_eq!(names(&target), ["n"]);
        assert_eq!(names(dir.path()), ["set"]);
        // An empty target folder is replaced without `overwrite`.
        let staged = dir.path().join("newer");
        fs::create_dir(&staged).unwrap();
        fs::remove_dir_all(&target).unwrap();
        fs::create_dir(&target).unwrap();
        replace_dir(&staged, &target, false).unwrap();
        assert_eq!(names(dir.path()), ["set"]);
    }
}
