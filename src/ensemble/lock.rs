//! The advisory lock on a study directory: one gearsim at a time writes it.
//!
//! `DIR/.gearsim.lock` is locked with `flock(2)` (exclusive, non-blocking)
//! and holds the holder's PID and host. The kernel drops the lock when the
//! holder exits, however it exits (a kill included), so a lock is never
//! stale; the file is removed when the holder is done, and one left by a
//! killed run is simply locked again. `flock` works on local filesystems and,
//! on Linux, on NFS (as a POSIX lock); on filesystems without locks the
//! lock is refused with the error. Platforms other than Unix take no lock.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

/// The lock file's name in a study directory (ignored as a study file).
pub const LOCK_FILE: &str = ".gearsim.lock";

/// Why a directory could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds it.
    #[error(
        "{dir} is in use by another gearsim ({holder}; lock {lock}); wait until it finishes, or stop it \
         (its finished chunks are kept) and then run again, with --resume to continue its study"
    )]
    Held {
        /// The directory.
        dir: String,
        /// "pid N on host H", as the holder wrote it.
        holder: String,
        /// The lock file.
        lock: String,
    },
    /// The lock file could not be created or locked.
    #[error("cannot lock {path}: {source}")]
    Io {
        /// The lock file.
        path: String,
        /// The error.
        source: io::Error,
    },
}

/// A held lock on a directory; dropped, it removes its file (and the
/// directory, when the lock created it and nothing else was written there).
#[derive(Debug)]
pub struct DirLock {
    file: Option<File>,
    path: PathBuf,
    created: Option<PathBuf>,
}

impl DirLock {
    /// Locks `dir` (created if missing) or says who holds it.
    pub fn acquire(dir: &Path) -> Result<DirLock, LockError> {
        let path = dir.join(LOCK_FILE);
        let io_err = |source| LockError::Io {
            path: path.display().to_string(),
            source,
        };
        let created = (!dir.exists()).then(|| dir.to_owned());
        fs::create_dir_all(dir).map_err(io_err)?;
        let mut lock = DirLock {
            file: None,
            path: path.clone(),
            created,
        };
        // The holder removes the file before it unlocks: a file locked after
        // that is no longer the one under the name, so open it again.
        for _ in 0..100 {
            let mut file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io_err)?;
            if !try_lock(&file).map_err(io_err)? {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                return Err(LockError::Held {
                    dir: dir.display().to_string(),
                    holder: holder_text(&text),
                    lock: path.display().to_string(),
                });
            }
            if is_same_file(&file, &path) {
                file.set_len(0).map_err(io_err)?;
                let me = format!("pid={}\nhost={}\n", std::process::id(), hostname());
                file.write_all(me.as_bytes()).map_err(io_err)?;
                lock.file = Some(file);
                return Ok(lock);
            }
        }
        Err(io_err(io::Error::other(
            "the lock file keeps being replaced",
        )))
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        if self.file.is_some() {
            // Removed while still locked (see acquire).
            let _ = fs::remove_file(&self.path);
            drop(self.file.take());
        }
        if let Some(dir) = &self.created {
            let _ = fs::remove_dir(dir);
        }
    }
}

/// "pid N on host H" from a lock file's text.
fn holder_text(text: &str) -> String {
    let field = |k: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(k))
            .map(str::trim)
            .filter(|v| !v.is_empty())
    };
    match (field("pid="), field("host=")) {
        (Some(p), Some(h)) => format!("pid {p} on host {h}"),
        _ => "a process that has not written its PID yet".to_owned(),
    }
}

#[cfg(unix)]
fn try_lock(file: &File) -> io::Result<bool> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock on a file descriptor this File owns.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Ok(true);
    }
    let e = io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Ok(false)
    } else {
        Err(e)
    }
}

#[cfg(not(unix))]
fn try_lock(_file: &File) -> io::Result<bool> {
    Ok(true)
}

#[cfg(unix)]
fn is_same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn is_same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

#[cfg(unix)]
fn hostname() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname writes at most buf.len() bytes into buf.
    let r = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    match r {
        0 if end > 0 => String::from_utf8_lossy(&buf[..end]).into_owned(),
        _ => "unknown".to_owned(),
    }
}

#[cfg(not(unix))]
fn hostname() -> String {
    std::env::var("COMPUTERNAME").unwrap_or_else(|_| "unknown".to_owned())
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_naming_the_holder_and_the_file_goes_with_the_lock() {
        let t = tempfile::tempdir().unwrap();
        let dir = t.path().join("new");
        let a = DirLock::acquire(&dir).unwrap();
        let e = DirLock::acquire(&dir).unwrap_err().to_string();
        let me = format!("pid {} on host {}", std::process::id(), hostname());
        assert!(e.contains(&me) && e.contains("--resume"), "{e}");
        drop(a);
        assert!(
            !dir.exists(),
            "the lock created the directory and removes it"
        );
        std::fs::create_dir(&dir).unwrap();
        let b = DirLock::acquire(&dir).unwrap();
        std::fs::write(dir.join("x"), "1").unwrap();
        drop(b);
        assert!(!dir.join(LOCK_FILE).exists());
        assert!(dir.join("x").exists());
    }
}
