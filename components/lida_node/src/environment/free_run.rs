//! Free-run: the world advances every `step_s / factor` of wall time whatever the agent does;
//! each step applies the newest command that arrived during it (none: the motors idle, and the
//! step counts as missed). The wall clock is here; the [`ProtocolDriver`] decides the protocol.

use super::Publishers;
use crate::message::{Body, Message};
use crate::node::{Event, NodeError};
use lida_environment::World;
use lida_runtime::{Action, Outcome, ProtocolDriver};
use lida_transport::encode;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Runs the protocol on the wall clock at `factor` × real time. Returns (finished, missed
/// steps): not finished when the launcher stopped the run first.
pub(super) fn drive_free_run(
    world: &mut World,
    mut driver: ProtocolDriver,
    factor: f64,
    publishers: &Publishers<'_>,
    rx: &mpsc::Receiver<Event>,
) -> Result<(bool, u64), NodeError> {
    if !(factor.is_finite() && factor > 0.0) {
        return Err(NodeError::BadRealTimeFactor(factor));
    }
    let period = Duration::from_secs_f64(world.config().time.step_s / factor);
    let mut missed = 0u64;
    let mut next = Instant::now();
    loop {
        match driver.next_action()? {
            Action::ResetWorld { trial } => world.start_trial(trial),
            Action::Sense(stamp) => {
                publishers.sense_and_publish(world, stamp)?;
                next += period;
                if !account_outputs_until(next, &mut driver, rx)? {
                    return Ok((false, missed));
                }
                driver.end_cycle()?;
            }
            Action::Apply { command, .. } => {
                missed += u64::from(command.is_none());
                world.apply_observed(command, |_, _| {})?;
            }
            Action::EndTrial { stamp } => {
                let metrics = publishers.end_trial(world, stamp)?;
                driver.end_trial(metrics)?;
            }
            Action::Finished => {
                Publishers::put(&publishers.report, encode(driver.report()))?;
                return Ok((true, missed));
            }
        }
    }
}

/// Accounts every SMS output that arrives until `deadline`; `false` if the launcher stopped
/// the run meanwhile.
fn account_outputs_until(
    deadline: Instant,
    driver: &mut ProtocolDriver,
    rx: &mpsc::Receiver<Event>,
) -> Result<bool, NodeError> {
    loop {
        let now = Instant::now();
        if now >= deadline {
            return Ok(true);
        }
        match rx.recv_timeout(deadline - now) {
            Ok(Event::Stop) => return Ok(false),
            Ok(Event::Input(
                0,
                Message {
                    stamp,
                    body: Body::Sms(out),
                },
            )) => driver.account(Outcome::of(&stamp, &out))?,
            Ok(Event::Failed(e)) => return Err(e),
            Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => return Err(NodeError::Closed),
        }
    }
}
