//! A sweep on a real Slurm: `munged`, `slurmctld` and `slurmd` started here as a one-node
//! cluster from a generated `slurm.conf` (its own ports, spool and state folders in a temp
//! dir, `proctrack/linuxproc`, `task/none`), the shipped `examples/slurm/sweep.sbatch`
//! submitted unmodified as a 3-task job array and `examples/slurm/merge.sbatch` after it with
//! `--dependency=afterok`; the merged database holds the rows of a local `lida sweep`. Every
//! daemon started is stopped by its pid. Needs root, `slurm-wlm` and `munge` (`.ci/run`
//! installs them); nothing of the machine's own Slurm or munge set-up is read or written.

mod common;

use common::results::{SAME_ROWS, rows};
use common::{lida, ok, root};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A one-node Slurm cluster in a temp dir; its daemons are killed by pid when dropped.
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
    daemons: Vec<Child>,
}

fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

fn hostname() -> String {
    let out = Command::new("hostname").arg("-s").output().unwrap();
    String::from_utf8(out.stdout).unwrap().trim().to_owned()
}

impl Cluster {
    fn start() -> Self {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o700)).unwrap();
        let base = dir.path().to_path_buf();
        let d = |name: &str| base.join(name).display().to_string();
        for folder in ["state", "spool", "munge"] {
            std::fs::create_dir_all(d(folder)).unwrap();
        }
        std::fs::set_permissions(d("munge"), std::fs::Permissions::from_mode(0o700)).unwrap();
        let mut key = vec![0u8; 1024];
        std::io::Read::read_exact(&mut std::fs::File::open("/dev/urandom").unwrap(), &mut key)
            .unwrap();
        std::fs::write(d("munge/key"), key).unwrap();
        std::fs::set_permissions(d("munge/key"), std::fs::Permissions::from_mode(0o400)).unwrap();
        let socket = d("munge/socket");
        let mut cluster = Self {
            conf: dir.path().join("slurm.conf"),
            dir,
            daemons: Vec::new(),
        };
        let munged = Command::new("munged")
            .args(["-F", "-f"])
            .arg(format!("--key-file={}", d("munge/key")))
            .arg(format!("--socket={socket}"))
            .arg(format!("--pid-file={}", d("munge/pid")))
            .arg(format!("--log-file={}", d("munge/log")))
            .arg(format!("--seed-file={}", d("munge/seed")))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("munged (munge) is installed");
        cluster.daemons.push(munged);
        wait_until("munged's socket", || Path::new(&socket).exists());
        let host = hostname();
        let conf = format!(
            "ClusterName=lidatest\nSlurmctldHost={host}\nAuthType=auth/munge\n\
             AuthInfo=socket={socket}\nCredType=cred/munge\nSlurmUser=root\n\
             SlurmctldPort={}\nSlurmdPort={}\nStateSaveLocation={}\nSlurmdSpoolDir={}\n\
             SlurmctldPidFile={}\nSlurmdPidFile={}\nSlurmctldLogFile={}\nSlurmdLogFile={}\n\
             ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
             SelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\nReturnToService=2\n\
             JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
             MpiDefault=none\nNodeName={host} CPUs=2 State=UNKNOWN\n\
             PartitionName=lida Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            free_port(),
            free_port(),
            d("state"),
            d("spool"),
            d("slurmctld.pid"),
            d("slurmd.pid"),
            d("slurmctld.log"),
            d("slurmd.log"),
        );
        std::fs::write(&cluster.conf, conf).unwrap();
        for daemon in ["slurmctld", "slurmd"] {
            let child = Command::new(daemon)
                .args(["-D", "-f"])
                .arg(&cluster.conf)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap_or_else(|e| panic!("{daemon} (slurm-wlm) is installed: {e}"));
            cluster.daemons.push(child);
        }
        wait_until("the node to be idle", || {
            cluster.run("sinfo", &["-h", "-o", "%T"]).trim() == "idle"
        });
        cluster
    }

    /// A Slurm command with this cluster's config; its standard output.
    fn run(&self, program: &str, args: &[&str]) -> String {
        let out = self.command(program).args(args).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf).current_dir(self.dir.path());
        c
    }

    /// `JobState` of every task of `job` (`scontrol show job`).
    fn states(&self, job: &str) -> Vec<String> {
        self.run("scontrol", &["show", "job", job])
            .split_whitespace()
            .filter_map(|w| w.strip_prefix("JobState="))
            .map(str::to_owned)
            .collect()
    }

    fn log(&self, name: &str) -> String {
        std::fs::read_to_string(self.dir.path().join(name)).unwrap_or_default()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // slurmd, slurmctld, munged: each by its pid.
        for child in self.daemons.iter_mut().rev() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn wait_until(what: &str, done: impl Fn() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !done() {
        assert!(Instant::now() < deadline, "waited too long for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// A small sweep: the paper's, two seeds, 2 trials of 60 steps.
fn small_sweep(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/paper.toml")).unwrap();
    let short: Vec<&str> = text
        .lines()
        .map(|line| match line.split(" =").next() {
            Some("seeds") => "seeds = [0, 1]",
            Some("trials") => "trials = 2",
            Some("steps") => "steps = 60",
            _ => line,
        })
        .collect();
    let file = dir.join("paper.toml");
    std::fs::write(&file, short.join("\n")).unwrap();
    file
}

#[test]
fn the_shipped_sbatch_files_run_a_sweep_as_a_job_array_and_merge_it() {
    let cluster = Cluster::start();
    let work = cluster.dir.path().join("work");
    std::fs::create_dir_all(&work).unwrap();
    let file = small_sweep(&work);
    let out = work.join("out");
    let sbatch = |script: &str, extra: &[&str], args: &[&Path]| {
        let output = cluster
            .command("sbatch")
            .arg("--parsable")
            .args(extra)
            .arg(format!("--chdir={}", root().display()))
            .arg(format!("--output={}/%x-%A_%a.out", work.display()))
            .arg(root().join("examples/slurm").join(script))
            .args(args)
            .env("LIDA", env!("CARGO_BIN_EXE_lida"))
            .output()
            .unwrap();
        ok(output, script).trim().to_owned()
    };
    let array = sbatch(
        "sweep.sbatch",
        &["--array=0-2"],
        &[file.as_path(), out.as_path()],
    );
    let after = format!("--dependency=afterok:{array}");
    let merge = sbatch("merge.sbatch", &[&after], &[out.as_path()]);
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let states = cluster.states(&merge);
        if states == ["COMPLETED"] {
            break;
        }
        let logs: Vec<String> = std::fs::read_dir(&work)
            .unwrap()
            .flatten()
            .filter(|e| e.path().extension().is_some_and(|x| x == "out"))
            .map(|e| std::fs::read_to_string(e.path()).unwrap_or_default())
            .collect();
        assert!(
            !states.iter().any(|s| s == "FAILED" || s == "CANCELLED") && Instant::now() < deadline,
            "merge job {merge}: {states:?}, array {:?}\nlogs: {logs:?}\nslurmctld: {}",
            cluster.states(&array),
            cluster.log("slurmctld.log")
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    assert_eq!(
        cluster.states(&array),
        ["COMPLETED"; 3],
        "every array task ended well"
    );
    for i in 0..3 {
        assert!(
            out.join(format!("shard-{i}/results.sqlite")).exists(),
            "shard {i}"
        );
    }
    let local = work.join("local");
    ok(
        lida()
            .arg("sweep")
            .arg(&file)
            .arg("--out")
            .arg(&local)
            .output()
            .unwrap(),
        "lida sweep",
    );
    let (merged, want) = (out.join("results.sqlite"), local.join("results.sqlite"));
    for sql in SAME_ROWS {
        let got = rows(&merged, sql);
        assert!(!got.is_empty(), "{sql}");
        assert_eq!(
            got,
            rows(&want, sql),
            "Slurm's merged rows against a local sweep's: {sql}"
        );
    }
}
