//! Which iceoryx2 node folders are stale, decided from the folders themselves, and their
//! removal.
//!
//! iceoryx2 keeps a folder per node under `<root>/nodes/<id>/` with the node's details file
//! (`iox2_node.details`, which names the owning `process = <pid>`), and monitor files
//! `<root>/nodes/iox2_<id>.node_monitor*` beside it. iceoryx2 removes a dead node itself when
//! it can; the folders it leaves are of two kinds, and both are removed here:
//! - a folder whose details name a process that no longer exists (the node's process was
//!   killed, and iceoryx2 no longer lists the node as one it could clean up: such folders lay
//!   around for hours, and at a58068f the launcher warned about them, telling the user to
//!   delete the folder "while no lida run is up", which a user on a shared host cannot know);
//! - a folder without details older than [`BROKEN_NODE_AGE`] (a process killed while it set its
//!   node up or took it down; a live process writes the details within moments).
//!
//! A folder whose process exists is never touched (it may be a live node; if the pid was
//! reused, the folder stays, which is harmless). Without `/proc` (not Linux) no process is
//! taken for gone.

use iceoryx2::config::Config;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How old a node folder without the node's details must be to be taken for one a killed
/// process left: a live process writes the details within moments of making the folder.
pub(super) const BROKEN_NODE_AGE: Duration = Duration::from_secs(10);

/// Why a node folder is stale.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stale {
    /// Its details name a process that is gone.
    DeadProcess(u32),
    /// It has no details and is older than the age given.
    NoDetails,
}

/// The `process = <pid>` a node's details file names.
fn owner(details: &Path) -> Option<u32> {
    let text = std::fs::read_to_string(details).ok()?;
    text.lines().find_map(|line| {
        let value = line.trim().strip_prefix("process")?.trim_start();
        value.strip_prefix('=')?.trim().parse().ok()
    })
}

/// Whether process `pid` exists (on Linux; elsewhere every process is taken to exist).
fn process_exists(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// Whether the node folder `folder` is stale, and why; `suffix` is the details file's.
fn stale(folder: &Path, suffix: &str, age: Duration) -> Option<Stale> {
    let details: Option<PathBuf> = std::fs::read_dir(folder).ok()?.flatten().find_map(|f| {
        let name = f.file_name().to_string_lossy().to_string();
        name.ends_with(suffix).then(|| f.path())
    });
    match details {
        Some(details) => match owner(&details) {
            Some(pid) if !process_exists(pid) => Some(Stale::DeadProcess(pid)),
            _ => None,
        },
        None => {
            let elapsed = std::fs::metadata(folder)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok());
            elapsed
                .is_some_and(|e| e >= age)
                .then_some(Stale::NoDetails)
        }
    }
}

/// Removes the stale node folders under `config`'s root (see the module doc), with the
/// monitor files of their nodes; returns how many folders went. Logged at info level: there is
/// nothing left for a user to do.
pub(super) fn remove_stale_node_folders(config: &Config, age: Duration) -> usize {
    let dir = PathBuf::from(config.global.root_path().to_string())
        .join(config.global.node.directory.to_string());
    let suffix = config.global.node.static_config_suffix.to_string();
    let prefix = config.global.prefix.to_string();
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return 0;
    };
    let mut removed = 0;
    for folder in entries.flatten().map(|e| e.path()).filter(|p| p.is_dir()) {
        let Some(why) = stale(&folder, &suffix, age) else {
            continue;
        };
        if std::fs::remove_dir_all(&folder).is_err() {
            continue;
        }
        removed += 1;
        let id = folder.file_name().unwrap_or_default().to_string_lossy();
        remove_monitor_files(&dir, &format!("{prefix}{id}."));
        match why {
            Stale::DeadProcess(pid) => tracing::info!(
                "removed the iceoryx2 node folder {} of process {pid}, which is gone",
                folder.display()
            ),
            Stale::NoDetails => tracing::info!(
                "removed the broken iceoryx2 node folder {}",
                folder.display()
            ),
        }
    }
    removed
}

/// Removes the files in `dir` whose names start with `start` (a node's monitor files).
fn remove_monitor_files(dir: &Path, start: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for file in entries.flatten() {
        let name = file.file_name().to_string_lossy().to_string();
        if name.starts_with(start) && file.path().is_file() {
            let _ = std::fs::remove_file(file.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::SemanticString;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Counts the events at WARN level or above, and records nothing else.
    struct Warnings(Arc<AtomicUsize>);

    impl tracing::Subscriber for Warnings {
        fn enabled(&self, _: &tracing::Metadata<'_>) -> bool {
            true
        }
        fn new_span(&self, _: &tracing::span::Attributes<'_>) -> tracing::span::Id {
            tracing::span::Id::from_u64(1)
        }
        fn record(&self, _: &tracing::span::Id, _: &tracing::span::Record<'_>) {}
        fn record_follows_from(&self, _: &tracing::span::Id, _: &tracing::span::Id) {}
        fn event(&self, event: &tracing::Event<'_>) {
            if *event.metadata().level() <= tracing::Level::WARN {
                self.0.fetch_add(1, Ordering::SeqCst);
            }
        }
        fn enter(&self, _: &tracing::span::Id) {}
        fn exit(&self, _: &tracing::span::Id) {}
    }

    /// A node folder `id` under `nodes` with a details file naming `process` (none: no
    /// details), and a monitor file beside it.
    fn node(nodes: &Path, id: &str, process: Option<u32>) -> PathBuf {
        let folder = nodes.join(id);
        std::fs::create_dir_all(&folder).unwrap();
        if let Some(pid) = process {
            let details = format!("executable = \"lida\"\nprocess = {pid}\nname = \"\"\n");
            std::fs::write(folder.join("iox2_node.details"), details).unwrap();
        }
        std::fs::write(nodes.join(format!("iox2_{id}.node_monitor")), b"").unwrap();
        folder
    }

    /// A pid that was a process a moment ago and is gone now.
    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        pid
    }

    #[test]
    fn a_dead_processs_node_folder_is_removed_without_a_warning_and_a_live_ones_kept() {
        let root = std::env::temp_dir().join(format!("lida-stale-nodes-{}", std::process::id()));
        let mut config = Config::default();
        let root_path = format!("{}/", root.display());
        config
            .global
            .set_root_path(&iceoryx2::prelude::Path::new(root_path.as_bytes()).unwrap());
        let nodes = root.join("nodes");
        let dead = node(&nodes, "101", Some(dead_pid()));
        let live = node(&nodes, "102", Some(std::process::id()));
        let broken = node(&nodes, "103", None);
        let warnings = Arc::new(AtomicUsize::new(0));
        let subscriber = Warnings(warnings.clone());
        let removed = tracing::subscriber::with_default(subscriber, || {
            // The folder without details is too young to be taken for a killed one.
            let young = remove_stale_node_folders(&config, Duration::from_secs(3600));
            assert!(!dead.exists() && live.exists() && broken.exists());
            young + remove_stale_node_folders(&config, Duration::ZERO)
        });
        assert_eq!(removed, 2);
        assert!(!dead.exists() && !broken.exists(), "the stale folders went");
        assert!(
            live.join("iox2_node.details").exists(),
            "the live one stays"
        );
        let monitors: Vec<String> = std::fs::read_dir(&nodes)
            .unwrap()
            .flatten()
            .map(|f| f.file_name().to_string_lossy().to_string())
            .filter(|n| n.ends_with(".node_monitor"))
            .collect();
        assert_eq!(monitors, ["iox2_102.node_monitor"], "with their monitors");
        assert_eq!(warnings.load(Ordering::SeqCst), 0, "no warning");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn the_owner_is_read_from_the_details() {
        let dir = tempfile_dir("owner");
        let details = dir.join("iox2_node.details");
        std::fs::write(
            &details,
            "executable = \"x\"\nprocess = 4242\nname = \"\"\n",
        )
        .unwrap();
        assert_eq!(owner(&details), Some(4242));
        std::fs::write(&details, "executable = \"x\"\n").unwrap();
        assert_eq!(owner(&details), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A fresh folder under the system temp dir.
    fn tempfile_dir(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("lida-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }
}
