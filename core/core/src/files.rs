//! Reading input files safely: only regular files, never more than a size cap.
//!
//! Every file a user names (task, tree and subtree, script, object, model) is read through
//! [`read_text`] or [`read_bytes`]. A FIFO, a device (`/dev/zero`), a folder or a file past the cap
//! is refused at once with an error that names the file, never its contents: reading a FIFO
//! would block forever and reading `/dev/zero` would fill memory.

use std::io::Read;
use std::path::{Path, PathBuf};

/// Cap on YAML and script files [bytes]: 16 MiB, far above any hand-written file.
pub const TEXT_FILE_MAX_BYTES: u64 = 16 << 20;

/// Cap on model files (weights, ONNX graphs, TorchScript) [bytes]: 1 GiB (a 4096-wide model is
/// about 140 MB).
pub const MODEL_FILE_MAX_BYTES: u64 = 1 << 30;

/// Why a file could not be read. Its message does not repeat the file's name; callers put the
/// name in front (`FILE:1:1: ...` or `cannot read model FILE: ...`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadError {
    /// What went wrong, in words.
    pub message: String,
    /// True when the file does not exist.
    pub not_found: bool,
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ReadError {}

fn error(message: impl Into<String>) -> ReadError {
    ReadError { message: message.into(), not_found: false }
}

/// Checks that `path` (links followed) is a regular file of at most `max_bytes`, without
/// opening it; returns its size.
pub fn check_regular(path: &Path, max_bytes: u64) -> Result<u64, ReadError> {
    let meta = std::fs::metadata(path).map_err(|e| ReadError {
        not_found: e.kind() == std::io::ErrorKind::NotFound,
        message: if e.kind() == std::io::ErrorKind::NotFound { "no such file".into() } else { e.to_string() },
    })?;
    let ft = meta.file_type();
    if ft.is_dir() {
        return Err(error("is a folder, not a file"));
    }
    if !ft.is_file() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            let kind = if ft.is_fifo() {
                "a FIFO (named pipe)"
            } else if ft.is_char_device() {
                "a character device"
            } else if ft.is_block_device() {
                "a block device"
            } else if ft.is_socket() {
                "a socket"
            } else {
                "not a regular file"
            };
            return Err(error(format!("is {kind}, not a regular file")));
        }
        #[cfg(not(unix))]
        return Err(error("is not a regular file"));
    }
    if meta.len() > max_bytes {
        return Err(error(format!("is {} bytes, more than the limit of {max_bytes} bytes", meta.len())));
    }
    Ok(meta.len())
}

/// Reads a regular file of at most `max_bytes`.
pub fn read_bytes(path: &Path, max_bytes: u64) -> Result<Vec<u8>, ReadError> {
    let len = check_regular(path, max_bytes)?;
    let f = std::fs::File::open(path).map_err(|e| error(e.to_string()))?;
    // The file may have grown since; never read past the cap.
    let mut bytes = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
    f.take(max_bytes + 1).read_to_end(&mut bytes).map_err(|e| error(e.to_string()))?;
    if bytes.len() as u64 > max_bytes {
        return Err(error(format!("grew past the limit of {max_bytes} bytes while being read")));
    }
    Ok(bytes)
}

/// Reads a regular UTF-8 text file of at most [`TEXT_FILE_MAX_BYTES`].
pub fn read_text(path: &Path) -> Result<String, ReadError> {
    let bytes = read_bytes(path, TEXT_FILE_MAX_BYTES)?;
    String::from_utf8(bytes).map_err(|e| {
        error(format!("is not UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to()))
    })
}

/// `name` relative to the folder of `base` (a task, tree or parameter file naming another file).
pub fn relative(base: &Path, name: &str) -> PathBuf {
    let p = Path::new(name);
    if p.is_absolute() { p.to_path_buf() } else { base.parent().unwrap_or(Path::new(".")).join(p) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("tacdiff-files-{}-{name}", std::process::id()))
    }

    #[test]
    fn regular_files_are_read_and_others_refused() {
        let p = temp("ok.yaml");
        std::fs::write(&p, "a: 1\n").expect("write");
        assert_eq!(read_text(&p).as_deref(), Ok("a: 1\n"));
        let e = read_bytes(&p, 3).err().map(|e| e.message);
        assert_eq!(e.as_deref(), Some("is 5 bytes, more than the limit of 3 bytes"));
        let _ = std::fs::remove_file(&p);
        let missing = read_text(&p).err();
        assert!(missing.is_some_and(|e| e.not_found && e.message == "no such file"));
        let dir = read_text(&std::env::temp_dir()).err().map(|e| e.message);
        assert_eq!(dir.as_deref(), Some("is a folder, not a file"));
    }

    #[cfg(unix)]
    #[test]
    fn devices_and_fifos_are_refused_without_reading() {
        let e = read_text(Path::new("/dev/zero")).err().map(|e| e.message);
        assert_eq!(e.as_deref(), Some("is a character device, not a regular file"));
        let fifo = temp("fifo");
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
        if made {
            // Opening a FIFO for reading would block until a writer comes: this must return.
            let e = read_text(&fifo).err().map(|e| e.message);
            assert_eq!(e.as_deref(), Some("is a FIFO (named pipe), not a regular file"));
            let _ = std::fs::remove_file(&fifo);
        }
    }

    #[test]
    fn binary_is_not_text() {
        let p = temp("bin");
        std::fs::write(&p, [b'a', 0xff, 0xfe]).expect("write");
        let e = read_text(&p).err().map(|e| e.message);
        assert_eq!(e.as_deref(), Some("is not UTF-8 text (invalid byte at offset 1)"));
        let _ = std::fs::remove_file(&p);
    }
}
