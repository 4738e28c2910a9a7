//! Which CPUs the launched processes may run on. A lockstep run on shared memory keeps every
//! CPU it can reach busy (each node polls its inputs for a while after each wake-up), so any
//! other work on those CPUs slows it several times that work's share. When the launcher
//! records, the recorder therefore gets a CPU of its own and the nodes the others
//! (`recorder_core = "own"`, the default), where the launcher may use at least two. Nodes that
//! share a single CPU poll briefly ([`ONE_CPU_SPIN_US`]) unless the placement says otherwise:
//! there a poller cannot see its input arrive while it holds the CPU, it only competes with the
//! process it waits for.

use std::process::Command;

/// The CPUs the launched processes run on: `None` leaves them where the launcher may run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CpuPlan {
    /// The recorder's CPUs.
    pub recorder: Option<Vec<usize>>,
    /// Every local node's CPUs.
    pub nodes: Option<Vec<usize>>,
}

/// How long, in µs, nodes pinned to one CPU poll after a wake-up unless the placement sets
/// `spin_us`: shorter than the default, because there a poller only competes with the
/// process it waits for (the measurements are in docs/performance.md).
pub const ONE_CPU_SPIN_US: u64 = 20;

impl CpuPlan {
    /// The nodes' poll when the plan puts them all on one CPU ([`ONE_CPU_SPIN_US`]); `None`
    /// otherwise (the nodes' default).
    pub fn nodes_spin_us(&self) -> Option<u64> {
        (self.nodes.as_ref()?.len() == 1).then_some(ONE_CPU_SPIN_US)
    }

    /// The plan for a run that records or is viewed (`recording`: a recorder or a viewer reads
    /// every cycle) or not, with the recorder (and the viewer) on a core of their own
    /// (`own_core`) or sharing them, given the CPUs the launcher may use (`allowed`,
    /// ascending): the recorder on the last one, the nodes on the rest. A run that does not
    /// record, or has fewer than two CPUs, pins nothing.
    pub fn new(allowed: &[usize], recording: bool, own_core: bool) -> Self {
        match allowed.split_last() {
            Some((&last, rest)) if recording && own_core && !rest.is_empty() => Self {
                recorder: Some(vec![last]),
                nodes: Some(rest.to_vec()),
            },
            _ => Self::default(),
        }
    }

    /// What it says, for the launcher's log (`None` when it pins nothing).
    pub fn describe(&self) -> Option<String> {
        let list = |cpus: &[usize]| {
            cpus.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(",")
        };
        match (&self.recorder, &self.nodes) {
            (None, None) => None,
            (recorder, nodes) => Some(format!(
                "recorder on CPU {}, nodes on CPU {}",
                recorder.as_deref().map_or("any".into(), list),
                nodes.as_deref().map_or("any".into(), list)
            )),
        }
    }
}

/// The CPUs this process may run on, ascending (empty if the kernel would not say).
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: an all-zero cpu_set_t is a valid empty set; sched_getaffinity only writes to it.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: `set` is a valid cpu_set_t of the size given.
    let got = unsafe { libc::sched_getaffinity(0, std::mem::size_of_val(&set), &mut set) };
    if got != 0 {
        return Vec::new();
    }
    (0..libc::CPU_SETSIZE as usize)
        // SAFETY: `cpu` is below CPU_SETSIZE, within the set.
        .filter(|&cpu| unsafe { libc::CPU_ISSET(cpu, &set) })
        .collect()
}

/// Makes the child that `command` starts run only on `cpus` (set between fork and exec, so
/// every thread it starts inherits it). A CPU the kernel refuses fails the spawn, naming why.
pub fn pin(command: &mut Command, cpus: &[usize]) {
    use std::os::unix::process::CommandExt;
    // SAFETY: an all-zero cpu_set_t is a valid empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &cpu in cpus.iter().filter(|&&c| c < libc::CPU_SETSIZE as usize) {
        // SAFETY: `cpu` is below CPU_SETSIZE, within the set.
        unsafe { libc::CPU_SET(cpu, &mut set) };
    }
    // SAFETY: the closure only makes one async-signal-safe system call on a set built before
    // the fork (it is copied, not allocated, in the child).
    unsafe {
        command.pre_exec(move || {
            if libc::sched_setaffinity(0, std::mem::size_of_val(&set), &set) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_recorder_gets_the_last_cpu_and_only_when_it_records_with_a_core_to_spare() {
        let plan = CpuPlan::new(&[0, 1, 2, 3], true, true);
        assert_eq!(plan.recorder, Some(vec![3]));
        assert_eq!(plan.nodes, Some(vec![0, 1, 2]));
        assert_eq!(
            plan.describe().unwrap(),
            "recorder on CPU 3, nodes on CPU 0,1,2"
        );
        assert_eq!(plan.nodes_spin_us(), None);
        let two = CpuPlan::new(&[2, 5], true, true);
        assert_eq!((two.recorder, two.nodes), (Some(vec![5]), Some(vec![2])));
        assert_eq!(
            CpuPlan::new(&[2, 5], true, true).nodes_spin_us(),
            Some(ONE_CPU_SPIN_US)
        );
        for none in [
            CpuPlan::new(&[0, 1], false, true),
            CpuPlan::new(&[0, 1], true, false),
            CpuPlan::new(&[0], true, true),
            CpuPlan::new(&[], true, true),
        ] {
            assert_eq!(none, CpuPlan::default());
            assert_eq!(none.describe(), None);
            assert_eq!(none.nodes_spin_us(), None);
        }
    }

    #[test]
    fn a_pinned_child_runs_on_its_cpus_only() {
        let allowed = allowed_cpus();
        assert!(!allowed.is_empty());
        let last = *allowed.last().unwrap();
        let mut command = Command::new("grep");
        command.args(["Cpus_allowed_list", "/proc/self/status"]);
        pin(&mut command, &[last]);
        let out = command.output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            text.split_whitespace().last(),
            Some(last.to_string().as_str()),
            "{text}"
        );
        // A CPU that does not exist fails the spawn rather than running anywhere.
        let mut command = Command::new("true");
        pin(&mut command, &[libc::CPU_SETSIZE as usize - 1]);
        assert!(command.status().is_err());
    }
}
