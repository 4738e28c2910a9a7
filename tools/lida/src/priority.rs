//! The live recorder's CPU priority. By default the recorder is a process like any other
//! (`normal`): the run's publishers wait for a recorder that falls behind rather than drop,
//! so a recorder starved of CPU slows the run to its own pace, and under a load that never
//! idles a recorder in the background barely advances (a restarted run's recording then lost
//! the frames still queued for it when the dead nodes' shared memory was cleaned up).
//! `background` runs it in `SCHED_IDLE` (only on CPU time nothing else wants) while it keeps
//! up, and at nice 19 under the normal scheduler while it catches up: for a machine with time
//! to spare. It starts up as if catching up (nice 19): in `SCHED_IDLE` on a loaded machine a
//! recorder can get no CPU at all before it is subscribed, and the launch waiting for it gives up.
//! Leaving `SCHED_IDLE` needs `CAP_SYS_NICE` or an `RLIMIT_NICE` of at least 1; where it is
//! not allowed (a probe on a throwaway thread says), the recorder stays at nice 19.

use clap::ValueEnum;

/// How the recorder shares the CPU with the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Priority {
    /// `SCHED_IDLE` while keeping up, nice 19 while catching up.
    Background,
    /// Nice 19 under the normal scheduler.
    Low,
    /// Unchanged (the default).
    Normal,
}

/// Messages drained in one tick above which the recorder counts as behind, and below which
/// it counts as caught up again.
const BEHIND: usize = 2000;
const CAUGHT_UP: usize = 200;

/// Applies a [`Priority`] to the recorder's threads and adapts it to the recorder's lag.
pub struct PriorityControl {
    priority: Priority,
    catching_up: bool,
}

impl PriorityControl {
    /// Applies `priority` to the calling thread: call it before any other thread starts, so
    /// that every thread of the process inherits it.
    pub fn start(priority: Priority) -> Self {
        if priority != Priority::Normal {
            // SAFETY: setpriority has no memory-safety preconditions.
            if unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, 19) } != 0 {
                warn_once("nice 19");
            }
        }
        let priority = match priority {
            // Under the normal scheduler until the first tick that drains little.
            Priority::Background if can_leave_idle() => Priority::Background,
            Priority::Background => {
                tracing::info!(
                    "the recorder could not return from SCHED_IDLE here: it runs at nice 19"
                );
                Priority::Low
            }
            other => other,
        };
        Self {
            catching_up: priority == Priority::Background,
            priority,
        }
    }

    /// Tells how many messages the last tick drained: in the background, a recorder that
    /// falls behind moves every thread to the normal scheduler until it has caught up.
    pub fn drained(&mut self, messages: usize) {
        if self.priority != Priority::Background {
            return;
        }
        let policy = if !self.catching_up && messages > BEHIND {
            self.catching_up = true;
            libc::SCHED_OTHER
        } else if self.catching_up && messages < CAUGHT_UP {
            self.catching_up = false;
            libc::SCHED_IDLE
        } else {
            return;
        };
        tracing::debug!(
            "recorder {} ({messages} messages in one tick)",
            if self.catching_up {
                "catching up"
            } else {
                "back in the background"
            }
        );
        for tid in threads() {
            set_policy(tid, policy);
        }
    }

    /// Whether the recorder is catching up (at the normal scheduler's lowest priority).
    #[cfg(test)]
    fn catching_up(&self) -> bool {
        self.catching_up
    }
}

/// Whether a thread may go to `SCHED_IDLE` and back, tried on a throwaway thread.
fn can_leave_idle() -> bool {
    std::thread::spawn(|| {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: `param` is a valid sched_param that outlives both calls.
        unsafe {
            libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) == 0
                && libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) == 0
        }
    })
    .join()
    .unwrap_or(false)
}

/// The thread ids of this process.
fn threads() -> Vec<libc::pid_t> {
    std::fs::read_dir("/proc/self/task")
        .map(|dir| {
            dir.filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
                .collect()
        })
        .unwrap_or_default()
}

fn set_policy(tid: libc::pid_t, policy: libc::c_int) {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: `param` is a valid sched_param that outlives the call.
    if unsafe { libc::sched_setscheduler(tid, policy, &param) } != 0 {
        warn_once(if policy == libc::SCHED_IDLE {
            "SCHED_IDLE"
        } else {
            "SCHED_OTHER"
        });
    }
}

fn warn_once(what: &str) {
    static WARNED: std::sync::Once = std::sync::Once::new();
    WARNED.call_once(|| {
        tracing::warn!(
            "cannot set the recorder's CPU priority ({what}): {}; it runs at normal priority",
            std::io::Error::last_os_error()
        );
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy_of(tid: libc::pid_t) -> libc::c_int {
        // SAFETY: no preconditions.
        unsafe { libc::sched_getscheduler(tid) }
    }

    #[test]
    fn background_starts_up_normally_goes_idle_and_catches_up_under_the_normal_scheduler() {
        // In a thread of its own: the policy sticks to the thread.
        std::thread::spawn(|| {
            let mut control = PriorityControl::start(Priority::Background);
            // Starting up: the normal scheduler, so that a loaded machine cannot starve it.
            assert!(control.catching_up());
            assert_eq!(policy_of(0), libc::SCHED_OTHER);
            // A thread that is already running when the recorder goes to the background.
            let (go, wait) = std::sync::mpsc::channel::<()>();
            let running = std::thread::spawn(move || {
                wait.recv().unwrap();
                policy_of(0)
            });
            // A tick that drains little: every thread goes to the background.
            control.drained(0);
            assert!(!control.catching_up());
            assert_eq!(policy_of(0), libc::SCHED_IDLE);
            go.send(()).unwrap();
            assert_eq!(
                running.join().unwrap(),
                libc::SCHED_IDLE,
                "a running thread"
            );
            let helper = std::thread::spawn(|| {
                // Threads started afterwards inherit the background policy.
                assert_eq!(policy_of(0), libc::SCHED_IDLE);
            });
            helper.join().unwrap();
            control.drained(BEHIND + 1);
            assert!(control.catching_up());
            assert_eq!(policy_of(0), libc::SCHED_OTHER);
            control.drained(BEHIND);
            assert!(control.catching_up(), "still behind");
            control.drained(0);
            assert!(!control.catching_up());
            assert_eq!(policy_of(0), libc::SCHED_IDLE);
        })
        .join()
        .unwrap();
    }
}
