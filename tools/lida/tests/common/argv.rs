//! A watch over every process's command line during a run (`ssh.rs`): no secret may appear in
//! one. It also notes the processes of the run's external components — those whose
//! environment says `LIDA_RUN_ID=<run>`, whose command lines need not name the run — with
//! their working folder, and checks that their environment holds no secret either.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// A process of an external component, as the watch first saw it.
#[derive(Clone, Debug)]
pub struct Seen {
    /// Its command line, words joined by spaces.
    pub cmdline: String,
    /// Its working folder.
    pub cwd: PathBuf,
    /// Whether `cwd/<file>` existed then, for each file asked about.
    pub files: BTreeMap<String, bool>,
    /// The mode of the Zenoh config in the private folder it runs in (`lida-external-*`, an
    /// ancestor of `cwd`), if there is one.
    pub zenoh_config_mode: Option<u32>,
}

/// Watches every process's command line until finished: whether one ever held `secret`, and
/// how many scans saw a node started over ssh (so the watch saw the run).
pub struct ArgvWatch {
    stop: Arc<AtomicBool>,
    leaked: Arc<Mutex<Vec<String>>>,
    remote_seen: Arc<AtomicUsize>,
    externals: Arc<Mutex<BTreeMap<u32, Seen>>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// What one scan needs.
struct Scan {
    secret: String,
    run_env: Vec<u8>,
    files: Vec<String>,
}

impl ArgvWatch {
    /// Watches for `secret` during run `run`.
    pub fn start(secret: String, run: &str) -> Self {
        Self::with_files(secret, run, &[])
    }

    /// [`ArgvWatch::start`], also noting whether each of `files` (relative to an external's
    /// working folder) exists when it is first seen.
    pub fn with_files(secret: String, run: &str, files: &[&str]) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let leaked = Arc::new(Mutex::new(Vec::new()));
        let remote_seen = Arc::new(AtomicUsize::new(0));
        let externals = Arc::new(Mutex::new(BTreeMap::new()));
        let scan = Scan {
            secret,
            run_env: format!("LIDA_RUN_ID={run}").into_bytes(),
            files: files.iter().map(|f| f.to_string()).collect(),
        };
        let (s, l, r, e) = (
            stop.clone(),
            leaked.clone(),
            remote_seen.clone(),
            externals.clone(),
        );
        let thread = std::thread::spawn(move || {
            while !s.load(Ordering::Relaxed) {
                scan.once(&l, &r, &e);
                std::thread::sleep(Duration::from_millis(20));
            }
        });
        Self {
            stop,
            leaked,
            remote_seen,
            externals,
            thread: Some(thread),
        }
    }

    /// Stops watching; the command lines (and external components' environments) that held
    /// the secret, and the scans that saw a remote node.
    pub fn finish(self) -> (Vec<String>, usize) {
        let (leaked, remote, _) = self.finish_all();
        (leaked, remote)
    }

    /// [`ArgvWatch::finish`], with the external components' processes seen, by pid.
    pub fn finish_all(mut self) -> (Vec<String>, usize, BTreeMap<u32, Seen>) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.join().unwrap();
        }
        let leaked = self.leaked.lock().unwrap().clone();
        let externals = self.externals.lock().unwrap().clone();
        (leaked, self.remote_seen.load(Ordering::Relaxed), externals)
    }
}

/// The processes of run `run`'s external components now, by pid (`files`: as for
/// [`ArgvWatch::with_files`]).
pub fn externals_of(run: &str, files: &[&str]) -> BTreeMap<u32, Seen> {
    let scan = Scan {
        secret: "\0".into(), // in no command line
        run_env: format!("LIDA_RUN_ID={run}").into_bytes(),
        files: files.iter().map(|f| f.to_string()).collect(),
    };
    let seen = Mutex::new(BTreeMap::new());
    scan.once(&Mutex::new(Vec::new()), &AtomicUsize::new(0), &seen);
    seen.into_inner().unwrap()
}

impl Scan {
    fn once(
        &self,
        leaked: &Mutex<Vec<String>>,
        remote_seen: &AtomicUsize,
        externals: &Mutex<BTreeMap<u32, Seen>>,
    ) {
        for entry in std::fs::read_dir("/proc").unwrap().flatten() {
            let Ok(raw) = std::fs::read(entry.path().join("cmdline")) else {
                continue;
            };
            let line = String::from_utf8_lossy(&raw).replace('\0', " ");
            if line.contains(&self.secret) {
                leaked.lock().unwrap().push(line.clone());
            }
            if line.contains("--run-stdin") {
                remote_seen.fetch_add(1, Ordering::Relaxed);
            }
            let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
                continue;
            };
            let Ok(environ) = std::fs::read(entry.path().join("environ")) else {
                continue;
            };
            if !environ.split(|b| *b == 0).any(|v| v == self.run_env) {
                continue;
            }
            if String::from_utf8_lossy(&environ).contains(&self.secret) {
                leaked
                    .lock()
                    .unwrap()
                    .push(format!("the environment of `{line}`"));
            }
            let Ok(cwd) = std::fs::read_link(entry.path().join("cwd")) else {
                continue;
            };
            let files = self
                .files
                .iter()
                .map(|f| (f.clone(), cwd.join(f).exists()))
                .collect();
            let private = cwd.ancestors().find(|a| {
                a.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("lida-external-"))
            });
            let zenoh_config_mode = private.and_then(|p| {
                use std::os::unix::fs::PermissionsExt;
                let meta = std::fs::metadata(p.join("zenoh.json5")).ok()?;
                Some(meta.permissions().mode() & 0o777)
            });
            externals.lock().unwrap().entry(pid).or_insert(Seen {
                cmdline: line,
                cwd,
                files,
                zenoh_config_mode,
            });
        }
    }
}
