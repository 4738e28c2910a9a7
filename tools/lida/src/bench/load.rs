//! A competing load for the bench: a thread that burns the CPU in bursts, to measure how much
//! of the lockstep's speed any other work on the machine costs (a recorder is such work).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A thread busy for `busy` of every `period` until stopped.
pub struct CompetingLoad {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Duration>,
    started: Instant,
}

/// The CPU time the calling thread has used.
fn thread_cpu_time() -> Duration {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for clock_gettime to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

impl CompetingLoad {
    /// Starts the load.
    pub fn start(busy: Duration, period: Duration) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("competing-load".into())
            .spawn(move || {
                let mut sink = 0u64;
                while !flag.load(Ordering::Relaxed) {
                    let burst = Instant::now();
                    while burst.elapsed() < busy {
                        sink = std::hint::black_box(sink.wrapping_mul(6364136223846793005) + 1);
                    }
                    std::thread::sleep(period.saturating_sub(busy));
                }
                thread_cpu_time()
            })?;
        Ok(Self {
            stop,
            thread,
            started: Instant::now(),
        })
    }

    /// Stops the load; returns the share of one core it used.
    pub fn stop(self) -> f64 {
        self.stop.store(true, Ordering::Relaxed);
        let elapsed = self.started.elapsed().as_secs_f64();
        let used = self.thread.join().unwrap_or_default().as_secs_f64();
        used / elapsed
    }
}
