//! Where the files of a dataset lie: data files in chunks, staging files, and the folder walks
//! that find, list, size and remove them.

use crate::error::{Result, io};
use crate::schema::CHUNKS_SIZE;
use std::path::{Path, PathBuf};

/// Folder of the finished episodes not yet in a closed data file.
pub const STAGING_DIR: &str = ".staging";

/// Path of data file number `file_no` (chunks of [`CHUNKS_SIZE`] files).
pub fn data_file_path(dir: &Path, chunk_index: u64, file_index: u64) -> PathBuf {
    dir.join(format!("data/chunk-{chunk_index:03}/file-{file_index:03}.parquet"))
}

pub(super) fn data_file_no_path(dir: &Path, file_no: u64) -> PathBuf {
    data_file_path(dir, file_no / CHUNKS_SIZE, file_no % CHUNKS_SIZE)
}

pub(super) fn staging_path(dir: &Path, episode: u64) -> PathBuf {
    dir.join(STAGING_DIR).join(format!("episode-{episode:06}.parquet"))
}

/// Removes the dataset in `dir` (its `meta`, `data` and staging folders, nothing else), for
/// `collect --restart`; returns the number of files removed. A folder without a dataset is left
/// as it is.
pub fn remove_dataset(dir: &Path) -> Result<u64> {
    let mut removed = 0;
    for k in ["meta", "data", STAGING_DIR] {
        let p = dir.join(k);
        if p.is_dir() {
            removed += count_files(&p);
            std::fs::remove_dir_all(&p).map_err(io(&p))?;
        }
    }
    Ok(removed)
}

fn count_files(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .map(|rd| rd.flatten().map(|e| if e.path().is_dir() { count_files(&e.path()) } else { 1 }).sum())
        .unwrap_or(0)
}

pub(super) fn remove_tmp_files(dir: &Path, removed: &mut Vec<PathBuf>) -> Result<()> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io(dir)(e)),
    };
    for entry in entries {
        let entry = entry.map_err(io(dir))?;
        let path = entry.path();
        let ft = entry.file_type().map_err(io(&path))?;
        if ft.is_dir() {
            remove_tmp_files(&path, removed)?;
        } else if path.extension().is_some_and(|e| e == "tmp") {
            std::fs::remove_file(&path).map_err(io(&path))?;
            removed.push(path);
        }
    }
    Ok(())
}

fn parse_numbered(name: &str, prefix: &str, suffix: &str) -> Option<u64> {
    name.strip_prefix(prefix)?.strip_suffix(suffix)?.parse().ok()
}

pub(super) fn sorted_numbered(dir: &Path, prefix: &str, suffix: &str) -> Result<Vec<(u64, PathBuf)>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(dir)(e)),
    };
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(io(dir))?;
        if let Some(n) = entry.file_name().to_str().and_then(|s| parse_numbered(s, prefix, suffix)) {
            out.push((n, entry.path()));
        }
    }
    out.sort();
    Ok(out)
}

/// Data files as (file number, path), in order.
pub(super) fn list_data_files(dir: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let mut out = Vec::new();
    for (chunk, chunk_dir) in sorted_numbered(&dir.join("data"), "chunk-", "")? {
        for (file, path) in sorted_numbered(&chunk_dir, "file-", ".parquet")? {
            out.push((chunk * CHUNKS_SIZE + file, path));
        }
    }
    Ok(out)
}

fn dir_size(path: &Path) -> u64 {
    let Ok(entries) = std::fs::read_dir(path) else { return 0 };
    entries
        .flatten()
        .map(|e| match e.file_type() {
            Ok(t) if t.is_dir() => dir_size(&e.path()),
            _ => e.metadata().map_or(0, |m| m.len()),
        })
        .sum()
}

/// Size of a folder and everything in it [bytes].
pub fn folder_size(path: &Path) -> u64 {
    dir_size(path)
}
