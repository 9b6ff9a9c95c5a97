//! Publishing files and folders so that a crash never leaves them half-written — one policy
//! for every crate:
//! - a file ([`write_atomic`], [`write_atomic_with`]): the bytes go to `<path>.tmp` beside the
//!   target, are flushed to the disk (fsync), and the temporary file is renamed over the
//!   target; then the directory is synced so the rename itself survives a power cut. A reader
//!   sees the old file or the new one, never a mixture. On failure (disk full, a read-only
//!   directory) the temporary file is removed and the target is left as it was.
//! - a folder ([`publish_dir`], or [`begin_partial`] … [`publish`] for a run that spans
//!   processes): everything is written into `<dir>.partial`, which is synced and renamed to
//!   `<dir>` only when complete, so `<dir>` either does not exist or is complete. A failed
//!   run leaves its `.partial` with the reason in [`FAILURE_FILE`] ([`record_failure`]), for
//!   inspection; publishing removes that file.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary name [`write_atomic`] writes `path` under first: `<path>.tmp`.
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    PathBuf::from(tmp)
}

/// Writes `bytes` to `path` atomically (see the module doc). Errors carry the path that
/// failed in their message.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// [`write_atomic`] for content streamed by `fill` (through a buffered writer), so a large
/// file need not be held in memory first.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temporary_path(path);
    let written = (|| {
        let mut f = BufWriter::new(File::create(&tmp)?);
        fill(&mut f)?;
        f.into_inner().map_err(|e| e.into_error())?.sync_all()
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(named(&tmp, e));
    }
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(named(path, e));
    }
    sync_dir(path)
}

fn named(p: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: {e}", p.display()))
}

/// The file a failed run leaves in its `.partial` folder: why it failed.
pub const FAILURE_FILE: &str = "FAILED";

/// The work folder of `dir`: `<dir>.partial`.
pub fn partial_path(dir: &Path) -> PathBuf {
    let mut work = dir.as_os_str().to_owned();
    work.push(".partial");
    PathBuf::from(work)
}

/// Starts publishing folder `dir`: creates `<dir>.partial` afresh (what a failed earlier
/// attempt left there is removed) and returns its path.
pub fn begin_partial(dir: &Path) -> std::io::Result<PathBuf> {
    let work = partial_path(dir);
    if work.exists() {
        std::fs::remove_dir_all(&work).map_err(|e| named(&work, e))?;
    }
    std::fs::create_dir_all(&work).map_err(|e| named(&work, e))?;
    Ok(work)
}

/// Records why the run writing `work` failed, in `work/`[`FAILURE_FILE`]. Best effort: the
/// caller is already reporting a failure, so a second one here is not raised.
pub fn record_failure(work: &Path, reason: &str) {
    let _ = write_atomic(&work.join(FAILURE_FILE), format!("{reason}\n").as_bytes());
}

/// Publishes the complete folder `work` (a `.partial`) as `dir`: removes a stale
/// [`FAILURE_FILE`], syncs the folder's entries, and renames it. An existing `dir` is
/// replaced when `replace` (moved aside, then removed once the new one is in place),
/// otherwise refused.
pub fn publish(work: &Path, dir: &Path, replace: bool) -> std::io::Result<()> {
    let failed = work.join(FAILURE_FILE);
    if failed.exists() {
        std::fs::remove_file(&failed).map_err(|e| named(&failed, e))?;
    }
    // `sync_dir` syncs the folder holding its argument: here `work` itself.
    sync_dir(&failed)?;
    let old = {
        let mut old = dir.as_os_str().to_owned();
        old.push(".old");
        PathBuf::from(old)
    };
    let had_old = dir.exists();
    if had_old {
        if !replace {
            return Err(named(
                dir,
                std::io::Error::new(std::io::ErrorKind::AlreadyExists, "already exists"),
            ));
        }
        let _ = std::fs::remove_dir_all(&old);
        std::fs::rename(dir, &old).map_err(|e| named(dir, e))?;
    }
    std::fs::rename(work, dir).map_err(|e| named(dir, e))?;
    if had_old {
        let _ = std::fs::remove_dir_all(&old);
    }
    sync_dir(dir)
}

/// A whole folder publication: `fill` writes into a fresh `<dir>.partial` ([`begin_partial`]);
/// on success the folder is published as `dir` ([`publish`]), on failure it stays with the
/// reason ([`record_failure`]) and `fill`'s error is returned. `io` turns this function's
/// own file errors into the caller's error type.
pub fn publish_dir<T, E: std::fmt::Display>(
    dir: &Path,
    replace: bool,
    fill: impl FnOnce(&Path) -> Result<T, E>,
    io: impl Fn(std::io::Error) -> E,
) -> Result<T, E> {
    let work = begin_partial(dir).map_err(&io)?;
    match fill(&work) {
        Ok(value) => {
            publish(&work, dir, replace).map_err(|e| {
                record_failure(&work, &e.to_string());
                io(e)
            })?;
            Ok(value)
        }
        Err(e) => {
            record_failure(&work, &e.to_string());
            Err(e)
        }
    }
}

/// Syncs the directory holding `path`, so renames and new entries in it are durable.
pub fn sync_dir(path: &Path) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    // Opening a directory read-only and fsyncing it is how POSIX makes its entries durable.
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", dir.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_target_and_leaves_no_temporary_file() {
        let dir = std::env::temp_dir().join(format!("flexswim-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.bin");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert!(!temporary_path(&path).exists());
        // A directory that does not exist: the error names the temporary file.
        let err = write_atomic(&dir.join("missing/b.bin"), b"x").unwrap_err();
        assert!(err.to_string().contains("missing/b.bin.tmp"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A folder appears only complete; a failed fill leaves `.partial` with its reason, and
    /// the next attempt starts afresh; an existing folder is replaced only when asked.
    #[test]
    fn folders_appear_only_complete() {
        let dir = std::env::temp_dir().join(format!("flexswim-dirs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("out");
        let io = |e: std::io::Error| e.to_string();
        let failed: Result<(), String> = publish_dir(
            &out,
            true,
            |w| {
                std::fs::write(w.join("half.csv"), "1,2").unwrap();
                Err("did not converge".to_string())
            },
            io,
        );
        assert_eq!(failed.unwrap_err(), "did not converge");
        assert!(!out.exists());
        let work = partial_path(&out);
        assert!(work.join("half.csv").exists());
        let reason = std::fs::read_to_string(work.join(FAILURE_FILE)).unwrap();
        assert_eq!(reason, "did not converge\n");

        let fill = |text: &'static str| {
            move |w: &Path| std::fs::write(w.join("a.csv"), text).map_err(|e| e.to_string())
        };
        publish_dir(&out, false, fill("first"), io).unwrap();
        assert!(!work.exists(), "the failed attempt's leftovers are gone");
        assert!(!out.join("half.csv").exists() && !out.join(FAILURE_FILE).exists());
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "first");
        let refused = publish_dir(&out, false, fill("second"), io).unwrap_err();
        assert!(refused.contains("already exists"), "{refused}");
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "first");
        publish_dir(&out, true, fill("second"), io).unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("a.csv")).unwrap(),
            "second"
        );
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["out"], "nothing but the published folder is left");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
