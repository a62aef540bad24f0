//! The command line's files: every read and write goes through here, so that an error names the
//! file and what was being done, the same way everywhere.

use crate::error::{Error, Result};
use std::path::Path;

/// The error of an I/O operation `what` ("write to", "read") on `path`.
pub fn error(what: &str, path: &Path, e: std::io::Error) -> Error {
    Error::Scene(format!("cannot {what} {}: {e}", path.display()))
}

/// Writes `bytes` to `path`.
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| error("write to", path, e))
}

/// Writes `bytes` to `path` through a temporary file renamed over it, so that a run killed while
/// writing leaves the previous file whole (state files).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    write(&tmp, bytes)?;
    std::fs::rename(&tmp, path).map_err(|e| error("write to", path, e))
}

/// Checks, before a run starts, that `path` can be written (`flag` names the option in the
/// error): a file that exists is left as it is, one that does not is created and removed again.
pub fn check_writable(path: &Path, flag: &str) -> Result<()> {
    let existed = path.exists();
    let r = std::fs::OpenOptions::new().append(true).create(true).open(path);
    if r.is_ok() && !existed {
        let _ = std::fs::remove_file(path);
    }
    r.map(drop).map_err(|e| Error::Scene(format!("{flag} {}: cannot write there: {e} (checked before the run starts)", path.display())))
}

/// Creates the folder `dir` and its parents.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| error("write to", dir, e))
}

/// Reads `path` whole; `what` says what it is ("the state file", "the packing").
pub fn read(path: &Path, what: &str) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| error(&format!("read {what}"), path, e))
}

/// Reads `path` as text; `what` says what it is.
pub fn read_text(path: &Path, what: &str) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| error(&format!("read {what}"), path, e))
}
