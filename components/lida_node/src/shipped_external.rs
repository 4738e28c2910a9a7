//! What an external component placed on another host is given besides the run: the files its
//! command names, and its host entry's `env`.
//!
//! The rule: every word of the command (the program included) that is a *relative* path to an
//! existing file or folder, from the graph file's folder (where the command runs), is
//! shipped — a folder whole, a file with the whole folder it lies in (its sibling modules and
//! data), everything under them, at most [`MAX_SHIPPED_BYTES`] in all. Absolute paths and
//! bare program names (`python3`) are the remote host's own. The remote side writes them
//! under a private temporary folder at their places relative to the graph's shipped copy,
//! runs the command there, and removes the folder when the command ends.

use crate::shipped::{ShipError, normal, rerooted};
use base64::Engine;
use lida_graph::External;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The most an external component's shipped folders may hold: 16 MiB.
pub const MAX_SHIPPED_BYTES: u64 = 16 << 20;

/// How deep a shipped folder is walked (a symlink loop ends here).
const MAX_DEPTH: usize = 32;

/// An external component's share of a run shipped to another host.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ShippedExternal {
    /// The files of the folders its command names.
    pub files: Vec<ShippedFile>,
    /// Environment variables of its host's entry (`[hosts.NAME] env`).
    pub env: BTreeMap<String, String>,
}

/// One file: where it is on the launcher's host, its permission bits and its bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShippedFile {
    /// Absolute, without `.` and `..`.
    pub path: PathBuf,
    /// Its mode's permission bits (an executable stays one).
    pub mode: u32,
    /// Its bytes, base64.
    pub data: String,
}

impl ShippedExternal {
    /// The folders `external`'s command names (component `name`), read whole, and `env`.
    pub fn of(
        name: &str,
        external: &External,
        env: BTreeMap<String, String>,
    ) -> Result<Self, ShipError> {
        let mut walk = Walk::default();
        for folder in folders(external) {
            walk.folder(&folder, 0).map_err(|e| match e {
                WalkError::TooLarge => ShipError::File {
                    path: folder.display().to_string(),
                    reason: format!(
                        "component `{name}` names this folder in its command, and with the \
                         rest it ships it holds more than {} MiB, the most shipped to another \
                         host: give the component a folder of its own",
                        MAX_SHIPPED_BYTES >> 20
                    ),
                },
                WalkError::Io(path, reason) => ShipError::File { path, reason },
            })?;
        }
        Ok(Self {
            files: walk.files,
            env,
        })
    }

    /// Writes every file under `root`, at its path there (as `ShippedFiles::load` does).
    pub fn write(&self, root: &Path) -> Result<(), ShipError> {
        use std::os::unix::fs::PermissionsExt;
        for file in &self.files {
            let at = rerooted(root, &file.path);
            let error = |reason: String| ShipError::File {
                path: at.display().to_string(),
                reason,
            };
            let bytes = base64::engine::general_purpose::STANDARD
                .decode(&file.data)
                .map_err(|e| error(format!("not base64: {e}")))?;
            if let Some(dir) = at.parent() {
                std::fs::create_dir_all(dir).map_err(|e| error(e.to_string()))?;
            }
            std::fs::write(&at, bytes).map_err(|e| error(e.to_string()))?;
            let mode = std::fs::Permissions::from_mode(file.mode & 0o755);
            std::fs::set_permissions(&at, mode).map_err(|e| error(e.to_string()))?;
        }
        Ok(())
    }
}

/// The folders of the relative paths in `external`'s command that exist: a folder itself, a
/// file's folder; each once, absolute and normal.
fn folders(external: &External) -> Vec<PathBuf> {
    let dir = std::path::absolute(&external.dir).unwrap_or_else(|_| external.dir.clone());
    let mut folders: Vec<PathBuf> = Vec::new();
    for word in &external.command {
        let path = Path::new(word);
        if word.is_empty() || path.is_absolute() {
            continue;
        }
        let at = normal(&dir.join(path));
        let folder = match std::fs::metadata(&at) {
            Ok(m) if m.is_dir() => at,
            Ok(_) => at.parent().map_or(at.clone(), Path::to_path_buf),
            Err(_) => continue,
        };
        if !folders.contains(&folder) {
            folders.push(folder);
        }
    }
    folders
}

/// The files found so far and their size.
#[derive(Default)]
struct Walk {
    files: Vec<ShippedFile>,
    seen: std::collections::BTreeSet<PathBuf>,
    total: u64,
}

enum WalkError {
    TooLarge,
    Io(String, String),
}

impl Walk {
    /// Adds every file under `folder` (not yet added), in name order.
    fn folder(&mut self, folder: &Path, depth: usize) -> Result<(), WalkError> {
        let io = |e: std::io::Error| WalkError::Io(folder.display().to_string(), e.to_string());
        if depth > MAX_DEPTH {
            return Err(WalkError::Io(
                folder.display().to_string(),
                format!("more than {MAX_DEPTH} folders deep (a symlink loop?)"),
            ));
        }
        let mut entries: Vec<PathBuf> = std::fs::read_dir(folder)
            .map_err(io)?
            .map(|e| e.map(|e| e.path()))
            .collect::<Result<_, _>>()
            .map_err(io)?;
        entries.sort();
        for path in entries {
            let Ok(meta) = std::fs::metadata(&path) else {
                continue; // a dangling symlink
            };
            if meta.is_dir() {
                self.folder(&path, depth + 1)?;
            } else if meta.is_file() && self.seen.insert(path.clone()) {
                self.file(&path, &meta)?;
            }
        }
        Ok(())
    }

    fn file(&mut self, path: &Path, meta: &std::fs::Metadata) -> Result<(), WalkError> {
        use std::os::unix::fs::PermissionsExt;
        self.total += meta.len();
        if self.total > MAX_SHIPPED_BYTES {
            return Err(WalkError::TooLarge);
        }
        let bytes = std::fs::read(path)
            .map_err(|e| WalkError::Io(path.display().to_string(), e.to_string()))?;
        self.files.push(ShippedFile {
            path: path.to_path_buf(),
            mode: meta.permissions().mode() & 0o777,
            data: base64::engine::general_purpose::STANDARD.encode(bytes),
        });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn external(dir: &Path, command: &[&str]) -> External {
        External {
            command: command.iter().map(|w| w.to_string()).collect(),
            dir: dir.to_path_buf(),
        }
    }

    #[test]
    fn the_folders_the_command_names_are_shipped_and_written_back() {
        use std::os::unix::fs::PermissionsExt;
        let tmp = tempfile::tempdir().unwrap();
        let (graphs, component) = (tmp.path().join("graphs"), tmp.path().join("comp"));
        std::fs::create_dir_all(component.join("data")).unwrap();
        std::fs::create_dir_all(&graphs).unwrap();
        std::fs::write(component.join("main.py"), "print(1)\n").unwrap();
        std::fs::write(component.join("data/table.bin"), [0u8, 255, 7]).unwrap();
        let run = component.join("run.sh");
        std::fs::write(&run, "#!/bin/sh\n").unwrap();
        std::fs::set_permissions(&run, std::fs::Permissions::from_mode(0o755)).unwrap();
        std::fs::write(graphs.join("g.toml"), "").unwrap();
        let words = [
            "python3",
            "../comp/main.py",
            "/usr/bin",
            "../comp/run.sh",
            "-x",
        ];
        let shipped =
            ShippedExternal::of("c", &external(&graphs, &words), Default::default()).unwrap();
        let paths: Vec<_> = shipped.files.iter().map(|f| f.path.clone()).collect();
        let want = ["data/table.bin", "main.py", "run.sh"].map(|p| component.join(p));
        assert_eq!(
            paths, want,
            "one folder, once; not the graph's, not /usr/bin"
        );
        let back = tempfile::tempdir().unwrap();
        shipped.write(back.path()).unwrap();
        let at = rerooted(back.path(), &component);
        assert_eq!(
            std::fs::read(at.join("data/table.bin")).unwrap(),
            [0, 255, 7]
        );
        let mode = std::fs::metadata(at.join("run.sh"))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o755, "an executable stays one");
    }

    #[test]
    fn a_folder_above_the_limit_is_refused_naming_it() {
        let tmp = tempfile::tempdir().unwrap();
        let big = std::fs::File::create(tmp.path().join("big")).unwrap();
        big.set_len(MAX_SHIPPED_BYTES + 1).unwrap();
        let e = ShippedExternal::of(
            "huge",
            &external(tmp.path(), &["./big"]),
            Default::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(&tmp.path().display().to_string()), "{e}");
        assert!(
            e.contains("component `huge`") && e.contains("16 MiB"),
            "{e}"
        );
    }
}
