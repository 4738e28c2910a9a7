//! Input files that cannot be read, or are not of their format (an MCAP recording, a sweep's
//! `results.sqlite`): checked before anything else starts, and, like a config error, the
//! command exits 2.

use std::io::Read;
use std::path::{Path, PathBuf};

/// An input that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("{}: {reason}", path.display())]
pub struct Unreadable {
    /// The file.
    pub path: PathBuf,
    /// Why.
    pub reason: String,
}

/// The first bytes of every MCAP file.
#[cfg_attr(not(feature = "bus"), allow(dead_code))]
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// The first bytes of every SQLite database.
const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

/// Whether `path` starts with `magic`; says what it is not otherwise.
fn check_magic(path: &Path, magic: &[u8], what: &str) -> Result<(), Unreadable> {
    let unreadable = |reason: String| Unreadable {
        path: path.to_path_buf(),
        reason,
    };
    let mut file =
        std::fs::File::open(path).map_err(|e| unreadable(format!("cannot read: {e}")))?;
    let mut head = vec![0; magic.len()];
    match file.read_exact(&mut head) {
        Ok(()) if head == magic => Ok(()),
        Ok(()) | Err(_) => Err(unreadable(format!(
            "not {what} (it does not start with the format's magic bytes)"
        ))),
    }
}

/// `path` is an MCAP file (by its magic bytes).
#[cfg_attr(not(feature = "bus"), allow(dead_code))]
pub fn check_mcap(path: &Path) -> Result<(), Unreadable> {
    check_magic(path, MCAP_MAGIC, "an MCAP recording")
}

/// `dir` holds a sweep's `results.sqlite`.
pub fn check_results(dir: &Path) -> Result<(), Unreadable> {
    if !dir.is_dir() {
        return Err(Unreadable {
            path: dir.to_path_buf(),
            reason: "no such folder (a sweep's output folder holds results.sqlite)".into(),
        });
    }
    check_magic(
        &dir.join("results.sqlite"),
        SQLITE_MAGIC,
        "an SQLite database",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magic_bytes_decide_and_the_error_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let notes = dir.path().join("notes.txt");
        std::fs::write(&notes, "not a recording").unwrap();
        let e = check_mcap(&notes).unwrap_err().to_string();
        assert!(
            e.starts_with(&notes.display().to_string()) && e.contains("not an MCAP"),
            "{e}"
        );
        let mcap = dir.path().join("r.mcap");
        std::fs::write(&mcap, b"\x89MCAP0\r\nrest").unwrap();
        assert!(check_mcap(&mcap).is_ok());
        let missing = check_mcap(&dir.path().join("none.mcap"))
            .unwrap_err()
            .to_string();
        assert!(missing.contains("cannot read"), "{missing}");
        let e = check_results(&dir.path().join("no-dir"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no such folder"), "{e}");
        let e = check_results(dir.path()).unwrap_err().to_string();
        assert!(e.contains("results.sqlite: cannot read"), "{e}");
    }
}
