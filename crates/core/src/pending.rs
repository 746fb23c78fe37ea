//! Files and folders being written, so that an interrupted run can remove them.
//!
//! Outputs are written to a hidden temporary file or folder beside their target and renamed into
//! place when complete, so a target is never partial. A run stopped by a signal (Ctrl-C, SIGTERM)
//! ends without running destructors, which would leave the temporary behind: writers register
//! it here while it exists ([`pending`]), and the command-line tool's signal handler removes
//! what is registered ([`remove_pending`]) before it exits.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// What is being written now: an id for each registration, and the path.
static PENDING: Mutex<Vec<(u64, PathBuf)>> = Mutex::new(Vec::new());

/// The id of the next registration.
static NEXT: Mutex<u64> = Mutex::new(0);

/// A temporary path registered by [`pending`]; dropping it unregisters the path (it does not
/// remove it: its writer does, or renames it into place).
#[derive(Debug)]
#[must_use = "the path is unregistered when this is dropped"]
pub struct Pending(u64);

/// Registers `path` (a temporary file or folder) until the returned guard is dropped.
pub fn pending(path: &Path) -> Pending {
    let id = {
        let mut next = NEXT.lock().unwrap_or_else(|p| p.into_inner());
        *next += 1;
        *next
    };
    PENDING
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .push((id, path.to_path_buf()));
    Pending(id)
}

impl Drop for Pending {
    fn drop(&mut self) {
        PENDING
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .retain(|(id, _)| *id != self.0);
    }
}

/// Removes every registered path that still exists (files and whole folders), and forgets them:
/// for a signal handler, just before the process exits. Errors are ignored (the path may have
/// just been renamed into place).
pub fn remove_pending() {
    let paths = std::mem::take(&mut *PENDING.lock().unwrap_or_else(|p| p.into_inner()));
    for (_, path) in paths {
        if path.is_dir() {
            let _ = std::fs::remove_dir_all(&path);
        } else {
            let _ = std::fs::remove_file(&path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registered_paths_are_removed_and_dropped_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(".partial");
        let folder = dir.path().join(".partial-dir");
        let done = dir.path().join(".done");
        std::fs::write(&file, "half").unwrap();
        std::fs::create_dir(&folder).unwrap();
        std::fs::write(folder.join("page.html"), "half").unwrap();
        std::fs::write(&done, "whole").unwrap();
        let _file = pending(&file);
        let _folder = pending(&folder);
        drop(pending(&done));
        remove_pending();
        assert!(!file.exists() && !folder.exists());
        assert!(done.exists(), "unregistered when its guard was dropped");
        // Forgotten once removed: a second call has nothing to do.
        std::fs::write(&file, "again").unwrap();
        remove_pending();
        assert!(file.exists());
    }
}
