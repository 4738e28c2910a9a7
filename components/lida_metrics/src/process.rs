//! A process's CPU time and resident memory, read from `/proc/<pid>/stat` and
//! `/proc/<pid>/status` (Linux; elsewhere they read as unknown).

use std::time::Instant;

/// One reading of a process.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProcessReading {
    /// CPU time (user + system) since it started, in seconds.
    pub cpu_seconds: Option<f64>,
    /// CPU use since the previous reading, in percent of one CPU.
    pub cpu_percent: Option<f64>,
    /// Resident memory, in bytes.
    pub rss_bytes: Option<u64>,
}

/// Reads a process again and again, for its CPU use between readings.
#[derive(Debug)]
pub struct ProcessMeter {
    pid: Option<u32>,
    previous: Option<(Instant, f64)>,
}

impl ProcessMeter {
    /// This process.
    pub fn new() -> Self {
        Self {
            pid: None,
            previous: None,
        }
    }

    /// Process `pid`.
    pub fn of(pid: u32) -> Self {
        Self {
            pid: Some(pid),
            previous: None,
        }
    }

    /// Reads it now.
    pub fn read(&mut self) -> ProcessReading {
        let dir = self.pid.map_or("self".to_owned(), |p| p.to_string());
        let cpu_seconds = std::fs::read_to_string(format!("/proc/{dir}/stat"))
            .ok()
            .and_then(|s| cpu_seconds(&s));
        let rss_bytes = std::fs::read_to_string(format!("/proc/{dir}/status"))
            .ok()
            .and_then(|s| rss_bytes(&s));
        let now = Instant::now();
        let cpu_percent = match (cpu_seconds, self.previous) {
            (Some(cpu), Some((then, before))) if now > then => {
                Some(100.0 * (cpu - before).max(0.0) / (now - then).as_secs_f64())
            }
            _ => None,
        };
        if let Some(cpu) = cpu_seconds {
            self.previous = Some((now, cpu));
        }
        ProcessReading {
            cpu_seconds,
            cpu_percent,
            rss_bytes,
        }
    }
}

impl Default for ProcessMeter {
    fn default() -> Self {
        Self::new()
    }
}

/// utime + stime of a `/proc/<pid>/stat` line, in seconds.
fn cpu_seconds(stat: &str) -> Option<f64> {
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // Fields 14 and 15 of the line are the 12th and 13th after the name.
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    // SAFETY: sysconf reads a constant of the system and has no preconditions.
    let per_second = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    (per_second > 0).then(|| ticks as f64 / per_second as f64)
}

/// `VmRSS` of a `/proc/<pid>/status`, in bytes.
fn rss_bytes(status: &str) -> Option<u64> {
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stat_line_is_read_after_a_name_with_spaces() {
        let line = "42 (a b) S 1 2 3 4 5 6 7 8 9 10 300 200 0 0 20 0 1 0 5 6 7";
        // SAFETY: as in cpu_seconds.
        let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
        assert_eq!(cpu_seconds(line), Some(500.0 / hz));
        assert_eq!(
            rss_bytes("Name:\tx\nVmRSS:\t  1024 kB\n"),
            Some(1024 * 1024)
        );
        assert_eq!(rss_bytes("Name:\tx\n"), None);
    }

    #[test]
    fn this_process_reads_as_using_memory_and_cpu() {
        let mut meter = ProcessMeter::new();
        let first = meter.read();
        assert!(first.rss_bytes.is_some_and(|b| b > 0));
        assert!(first.cpu_seconds.is_some());
        assert_eq!(first.cpu_percent, None, "no earlier reading");
        let mut x = 0u64;
        for i in 0..2_000_000u64 {
            x = x.wrapping_mul(31).wrapping_add(i);
        }
        std::hint::black_box(x);
        assert!(meter.read().cpu_percent.is_some());
    }
}
