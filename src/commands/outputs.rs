//! Output paths checked before the work: a run of minutes or hours must not end in "cannot
//! write" and lose its results.

use std::path::{Path, PathBuf};

/// The path itself, or its nearest ancestor that exists (`.` for a bare relative name).
fn nearest_existing(path: &Path) -> PathBuf {
    let mut p = path.to_path_buf();
    loop {
        if p.as_os_str().is_empty() {
            return PathBuf::from(".");
        }
        if p.exists() {
            return p;
        }
        if !p.pop() {
            return PathBuf::from(".");
        }
    }
}

/// Creates and removes a probe file in the folder `dir`.
fn probe_writable(dir: &Path, flag: &str, what: &Path) -> anyhow::Result<()> {
    let probe = dir.join(format!(".tacdiff-write-check-{}", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(anyhow::anyhow!("{flag} {}: cannot write in {}: {e}", what.display(), dir.display())),
    }
}

/// A folder that can be created (or exists) and written in. Nothing is created.
pub fn check_dir(path: &Path, flag: &str) -> anyhow::Result<()> {
    let base = nearest_existing(path);
    if !base.is_dir() {
        return Err(anyhow::Error::msg(if base == path {
            format!("{flag} {}: exists and is not a folder", path.display())
        } else {
            format!("{flag} {}: {} is not a folder", path.display(), base.display())
        }));
    }
    probe_writable(&base, flag, path)
}

/// A file that can be written: an existing regular file that opens for writing, or a new one
/// in an existing, writable folder. Nothing is created or truncated.
pub fn check_file(path: &Path, flag: &str) -> anyhow::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => {
            Err(anyhow::anyhow!("{flag} {}: is a folder; give a file name", path.display()))
        }
        Ok(m) if !m.is_file() => {
            Err(anyhow::anyhow!("{flag} {}: exists and is not a regular file", path.display()))
        }
        Ok(_) => std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map(|_| ())
            .map_err(|e| anyhow::anyhow!("{flag} {}: cannot write: {e}", path.display())),
        Err(_) => {
            let parent = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                _ => PathBuf::from("."),
            };
            if !parent.is_dir() {
                return Err(anyhow::anyhow!(
                    "{flag} {}: folder {} does not exist",
                    path.display(),
                    parent.display()
                ));
            }
            probe_writable(&parent, flag, path)
        }
    }
}
