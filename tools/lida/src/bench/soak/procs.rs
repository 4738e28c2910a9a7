//! The soak's processes: the launcher (this process), the recorder and each component's node,
//! found by their command lines, with their resident memory and open files read from `/proc`.

/// One process of the run.
#[derive(Clone, Debug)]
pub struct Proc {
    /// `launcher`, `recorder` or the component's name.
    pub role: String,
    /// Its pid.
    pub pid: u32,
    /// `VmRSS` of `/proc/PID/status`, in KiB.
    pub rss_kib: u64,
    /// Entries of `/proc/PID/fd`.
    pub fds: u64,
}

/// The run's processes at one moment.
#[derive(Clone, Debug, Default)]
pub struct Sample {
    /// Every process found, in the order of `/proc`.
    pub procs: Vec<Proc>,
}

impl Sample {
    /// Whether the launcher, the recorder and every component were found.
    pub fn is_complete(&self, components: &[String]) -> bool {
        ["launcher", "recorder"]
            .iter()
            .copied()
            .chain(components.iter().map(String::as_str))
            .all(|role| self.procs.iter().any(|p| p.role == role))
    }

    /// The pid of the node of `component`.
    pub fn pid_of(&self, component: &str) -> Option<u32> {
        self.procs
            .iter()
            .find(|p| p.role == component)
            .map(|p| p.pid)
    }

    fn of(&self, role: &str) -> Option<&Proc> {
        self.procs.iter().find(|p| p.role == role)
    }
}

/// The run's processes now: this one, and those whose command line names `run` and is a
/// `lida record` or a `lida node` of one of `components`.
pub fn sample(run: &str, components: &[String]) -> Sample {
    let mut procs = Vec::new();
    let me = std::process::id();
    if let Some(p) = read(me, "launcher") {
        procs.push(p);
    }
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Sample { procs };
    };
    for entry in entries.flatten() {
        let Some(pid) = entry
            .file_name()
            .to_str()
            .and_then(|s| s.parse::<u32>().ok())
        else {
            continue;
        };
        if pid == me {
            continue;
        }
        let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<&[u8]> = cmd.split(|b| *b == 0).collect();
        if args.len() < 3 || !args.contains(&run.as_bytes()) {
            continue;
        }
        let role = match args[1] {
            b"record" => "recorder".to_owned(),
            b"node" => match components.iter().find(|c| c.as_bytes() == args[2]) {
                Some(c) => c.clone(),
                None => continue,
            },
            _ => continue,
        };
        procs.extend(read(pid, &role));
    }
    Sample { procs }
}

/// `pid`'s resident memory and open files, if it still runs.
fn read(pid: u32, role: &str) -> Option<Proc> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let rss_kib = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    let fds = std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count() as u64;
    Some(Proc {
        role: role.to_owned(),
        pid,
        rss_kib,
        fds,
    })
}

/// Prints each role's memory and open files at `first` and `last`, their change in percent,
/// and the totals.
pub fn print_change(first: &Sample, last: &Sample) {
    let pct = |a: u64, b: u64| (b as f64 / a.max(1) as f64 - 1.0) * 100.0;
    println!("soak: process      RSS start → end (KiB)        open files start → end");
    let (mut rss, mut fds) = ((0, 0), (0, 0));
    for p in &first.procs {
        let Some(q) = last.of(&p.role) else { continue };
        rss = (rss.0 + p.rss_kib, rss.1 + q.rss_kib);
        fds = (fds.0 + p.fds, fds.1 + q.fds);
        let restarted = if p.pid == q.pid { "" } else { " (restarted)" };
        println!(
            "soak: {:<12} {:>8} → {:>8} ({:+5.1}%)   {:>4} → {:>4} ({:+5.1}%){restarted}",
            p.role,
            p.rss_kib,
            q.rss_kib,
            pct(p.rss_kib, q.rss_kib),
            p.fds,
            q.fds,
            pct(p.fds, q.fds)
        );
    }
    println!(
        "soak: all          {:>8} → {:>8} ({:+5.1}%)   {:>4} → {:>4} ({:+5.1}%)",
        rss.0,
        rss.1,
        pct(rss.0, rss.1),
        fds.0,
        fds.1,
        pct(fds.0, fds.1)
    );
}
