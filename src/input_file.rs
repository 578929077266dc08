//! Reading a file a user (or a robot description from the network) names: only regular files,
//! and never more than a stated number of bytes.
//!
//! Why: `std::fs::read` on `/dev/zero` grows without end, on a FIFO it blocks forever, and on a
//! directory it fails with an error that callers used to report as "not found". Every input file
//! of the crate (URDF, SRDF, pairs config, meshes, parameter files) goes through [`read_bounded`],
//! which says exactly which of these it met.

use std::io::Read;
use std::path::{Path, PathBuf};

/// What kind of thing a path names, when it is not a readable regular file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpecialFile {
    Directory,
    Fifo,
    Socket,
    CharacterDevice,
    BlockDevice,
    Other,
}

impl std::fmt::Display for SpecialFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SpecialFile::Directory => "a directory",
            SpecialFile::Fifo => "a FIFO (named pipe)",
            SpecialFile::Socket => "a socket",
            SpecialFile::CharacterDevice => "a character device",
            SpecialFile::BlockDevice => "a block device",
            SpecialFile::Other => "not a regular file",
        })
    }
}

/// Why an input file could not be read. `what` names the role of the file ("URDF", "mesh", ...).
#[derive(Debug, thiserror::Error)]
pub enum InputFileError {
    #[error("{what} {}: no such file", path.display())]
    NotFound { what: &'static str, path: PathBuf },
    #[error("{what} {}: is {kind}, not a regular file{}", path.display(), symlink_note(target.as_deref()))]
    NotRegular { what: &'static str, path: PathBuf, kind: SpecialFile, target: Option<PathBuf> },
    #[error("{what} {}: {bytes} bytes is more than the limit of {limit} bytes (docs/reliability.md)", path.display())]
    TooLarge { what: &'static str, path: PathBuf, bytes: u64, limit: u64 },
    #[error("{what} {}: {source}", path.display())]
    Io { what: &'static str, path: PathBuf, source: std::io::Error },
    #[error("{what} {}: not UTF-8 text (first invalid byte at offset {offset})", path.display())]
    NotUtf8 { what: &'static str, path: PathBuf, offset: usize },
}

fn symlink_note(target: Option<&Path>) -> String {
    match target {
        Some(t) => format!(" (a symbolic link to {})", t.display()),
        None => String::new(),
    }
}

impl InputFileError {
    /// The path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            InputFileError::NotFound { path, .. }
            | InputFileError::NotRegular { path, .. }
            | InputFileError::TooLarge { path, .. }
            | InputFileError::Io { path, .. }
            | InputFileError::NotUtf8 { path, .. } => path,
        }
    }
}

/// Checks that `path` names a regular file (following symbolic links) and returns its size.
pub fn check_regular(path: &Path, what: &'static str) -> Result<u64, InputFileError> {
    use std::os::unix::fs::FileTypeExt;
    let meta = std::fs::metadata(path).map_err(|source| match source.kind() {
        std::io::ErrorKind::NotFound => InputFileError::NotFound { what, path: path.to_path_buf() },
        _ => InputFileError::Io { what, path: path.to_path_buf(), source },
    })?;
    let ft = meta.file_type();
    if ft.is_file() {
        return Ok(meta.len());
    }
    let kind = if ft.is_dir() {
        SpecialFile::Directory
    } else if ft.is_fifo() {
        SpecialFile::Fifo
    } else if ft.is_socket() {
        SpecialFile::Socket
    } else if ft.is_char_device() {
        SpecialFile::CharacterDevice
    } else if ft.is_block_device() {
        SpecialFile::BlockDevice
    } else {
        SpecialFile::Other
    };
    let target = std::fs::read_link(path).ok();
    Err(InputFileError::NotRegular { what, path: path.to_path_buf(), kind, target })
}

/// Reads a regular file of at most `limit` bytes. A file that grows while it is read is cut at
/// `limit + 1` bytes and refused, so the memory used is bounded whatever the file does.
pub fn read_bounded(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>, InputFileError> {
    let size = check_regular(path, what)?;
    if size > limit {
        return Err(InputFileError::TooLarge { what, path: path.to_path_buf(), bytes: size, limit });
    }
    let io = |source| InputFileError::Io { what, path: path.to_path_buf(), source };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(InputFileError::TooLarge { what, path: path.to_path_buf(), bytes: bytes.len() as u64, limit });
    }
    Ok(bytes)
}

/// As [`read_bounded`], for a text file that must be UTF-8.
pub fn read_bounded_text(path: &Path, limit: u64, what: &'static str) -> Result<String, InputFileError> {
    let bytes = read_bounded(path, limit, what)?;
    String::from_utf8(bytes).map_err(|e| InputFileError::NotUtf8 {
        what,
        path: path.to_path_buf(),
        offset: e.utf8_error().valid_up_to(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_are_named() {
        let dir = std::env::temp_dir();
        let err = read_bounded(&dir, 10, "URDF").unwrap_err();
        assert!(matches!(err, InputFileError::NotRegular { kind: SpecialFile::Directory, .. }), "{err}");
        let err = read_bounded(Path::new("/dev/zero"), 10, "URDF").unwrap_err();
        assert!(matches!(err, InputFileError::NotRegular { kind: SpecialFile::CharacterDevice, .. }), "{err}");
        let err = read_bounded(Path::new("/nonexistent/x.urdf"), 10, "URDF").unwrap_err();
        assert!(matches!(err, InputFileError::NotFound { .. }), "{err}");
    }

    #[test]
    fn size_limit_and_text() {
        let dir = std::env::temp_dir().join(format!("ldm_input_file_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("f.txt");
        std::fs::write(&path, b"hello").unwrap();
        assert_eq!(read_bounded_text(&path, 5, "config").unwrap(), "hello");
        let err = read_bounded(&path, 4, "config").unwrap_err();
        assert!(matches!(err, InputFileError::TooLarge { bytes: 5, limit: 4, .. }), "{err}");
        std::fs::write(&path, [0xffu8, 0xfe]).unwrap();
        assert!(matches!(
            read_bounded_text(&path, 5, "config").unwrap_err(),
            InputFileError::NotUtf8 { offset: 0, .. }
        ));
        let link = dir.join("zero");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let err = read_bounded(&link, 10, "mesh").unwrap_err();
        assert!(err.to_string().contains("symbolic link to /dev/zero"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
