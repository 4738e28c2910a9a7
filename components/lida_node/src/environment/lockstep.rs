//! Lockstep: the environment stepped by the SMS's outputs, in the callback that delivers them
//! (no thread hand-off). The [`ProtocolDriver`] says what each output leads to; this does it
//! on the world and the bus.

use super::{FrameSink, Publishers};
use crate::frames::substep_frame;
use crate::node::NodeError;
use lida_core::{SmsCycle, Stamp};
use lida_environment::World;
use lida_runtime::{Action, ComponentCheckpoint, Outcome, ProtocolDriver};
use lida_transport::encode;

/// The lockstep run: each output of the cycle in flight is accounted, its command applied
/// (publishing the substep frames), and the next cycle's frame sensed and published.
pub(super) struct EnvironmentLockstep {
    world: World,
    driver: ProtocolDriver,
    publishers: Publishers<'static>,
    /// Finished or failed: later messages are ignored.
    pub(super) ended: bool,
    /// Its cycles' meter: from an SMS output in to the next frame out (metrics).
    pub(super) meter: lida_metrics::Meter,
}

impl EnvironmentLockstep {
    /// Starts the run and publishes its first frame (with no trial at all, the report).
    /// Returns it, and whether the run is over already.
    pub(super) fn start(
        world: World,
        driver: ProtocolDriver,
        publishers: Publishers<'static>,
    ) -> Result<(Self, bool), NodeError> {
        let mut lockstep = Self {
            world,
            driver,
            publishers,
            ended: false,
            meter: lida_metrics::Meter::off(), // metrics
        };
        let over = lockstep.advance()?;
        Ok((lockstep, over))
    }

    /// The SMS's output for the cycle in flight; `Ok(true)` once the run is over.
    pub(super) fn on_sms(&mut self, stamp: &Stamp, out: &SmsCycle) -> Result<bool, NodeError> {
        let started = self.meter.start(); // metrics
        self.driver.outcome(Outcome::of(stamp, out))?;
        let over = self.advance()?;
        // metrics: the frame it published (the substeps ride with it).
        self.meter.end(started, lida_metrics::Cycle::of(stamp, 1));
        if over {
            lida_metrics::global().flush(stamp.run_id.as_str());
        }
        Ok(over)
    }

    /// Does what the driver says until it awaits the SMS's next output (`false`) or the run
    /// is over (`true`).
    fn advance(&mut self) -> Result<bool, NodeError> {
        loop {
            match self.driver.next_action()? {
                Action::ResetWorld { trial } => {
                    self.world.start_trial(trial);
                    self.publish_checkpoint(trial)?;
                }
                Action::Sense(stamp) => {
                    self.publishers.sense_and_publish(&mut self.world, stamp)?;
                    return Ok(false);
                }
                Action::Apply { stamp, command } => self.apply(&stamp, command)?,
                Action::EndTrial { stamp } => {
                    let metrics = self.publishers.end_trial(&self.world, stamp)?;
                    self.driver.end_trial(metrics)?;
                }
                Action::Finished => {
                    Publishers::put(&self.publishers.report, encode(self.driver.report()))?;
                    return Ok(true);
                }
            }
        }
    }

    /// Publishes the accounting at the start of `trial`, if checkpoints were asked for.
    fn publish_checkpoint(&self, trial: u32) -> Result<(), NodeError> {
        let (Some(publisher), Some(state)) =
            (&self.publishers.checkpoint, self.driver.checkpoint())
        else {
            return Ok(());
        };
        let state =
            lida_runtime::checkpoint::ModuleState::of(&state).map_err(|e| NodeError::Publish {
                key: publisher.key_expr().to_string(),
                reason: e.to_string(),
            })?;
        Publishers::put(publisher, encode(&ComponentCheckpoint { trial, state }))
    }

    /// Steps the world with the command of cycle `stamp`, publishing the substep frames.
    fn apply(&mut self, stamp: &Stamp, command: Option<usize>) -> Result<(), NodeError> {
        let frames = &self.publishers.frames;
        // Sensory Memory wakes while the world steps, and polls for the frames.
        if let FrameSink::Shm(p) = frames {
            p.wake();
        }
        let mut sent = Ok(());
        self.world.apply_observed(command, |substep, w| {
            if sent.is_ok() {
                sent = frames.raw(&substep_frame(
                    stamp,
                    substep,
                    w.robot_pose(),
                    &w.box_poses(),
                ));
            }
        })?;
        sent
    }
}
