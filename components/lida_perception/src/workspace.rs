//! The Global Workspace: coalitions compete; the most active one wins if it reaches the
//! activation threshold and the refractory period since the last broadcast has passed. The
//! winner's content is broadcast.

use lida_core::config::GlobalWorkspaceConfig;
use lida_core::{Broadcast, Coalition, Component, InvalidConfig};

/// The Global Workspace.
#[derive(Clone, Debug)]
pub struct GlobalWorkspace {
    threshold: f64,
    refractory: u32,
    since_broadcast: Option<u32>,
    broadcasts: u64,
}

impl GlobalWorkspace {
    /// Builds the workspace.
    pub fn new(config: &GlobalWorkspaceConfig) -> Result<Self, InvalidConfig> {
        if !config.activation_threshold.is_finite() {
            return Err(InvalidConfig::new(
                "global_workspace.activation_threshold",
                "must be finite",
            ));
        }
        Ok(Self {
            threshold: config.activation_threshold,
            refractory: config.refractory_cycles,
            since_broadcast: None,
            broadcasts: 0,
        })
    }

    /// Broadcasts made so far in the run.
    pub fn broadcasts(&self) -> u64 {
        self.broadcasts
    }

    /// Sets the count of broadcasts (a checkpoint's, when a run resumes).
    pub fn set_broadcasts(&mut self, broadcasts: u64) {
        self.broadcasts = broadcasts;
    }

    /// LIDA's competition for consciousness among this cycle's coalitions, given in the
    /// graph's order: outside the refractory period, the most active coalition at or above
    /// the threshold wins and is broadcast; on a tie the first one (in graph order) wins.
    pub fn compete<'a>(
        &mut self,
        coalitions: impl IntoIterator<Item = &'a Coalition>,
    ) -> Option<Broadcast> {
        let in_refractory = self.since_broadcast.is_some_and(|c| c < self.refractory);
        if let Some(c) = self.since_broadcast.as_mut() {
            *c = c.saturating_add(1);
        }
        if in_refractory {
            return None;
        }
        let winner = coalitions
            .into_iter()
            .filter(|c| c.activation >= self.threshold)
            .fold(None::<&Coalition>, |best, c| match best {
                Some(b) if b.activation >= c.activation => Some(b),
                _ => Some(c),
            })?;
        self.since_broadcast = Some(0);
        self.broadcasts += 1;
        Some(Broadcast {
            codelet: winner.codelet.clone(),
            content: winner.content.clone(),
            activation: winner.activation,
        })
    }
}

impl Component for GlobalWorkspace {
    type Input<'a> = &'a [Coalition];
    type Output = Option<Broadcast>;

    fn name(&self) -> &'static str {
        "global_workspace"
    }

    fn start_trial(&mut self, _trial: u32) {
        self.since_broadcast = None;
    }

    fn process(&mut self, coalitions: &[Coalition]) -> Option<Broadcast> {
        self.compete(coalitions)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lida_core::Situation;

    fn coalition(step: u32, activation: f64) -> Coalition {
        Coalition {
            codelet: format!("c{step}"),
            content: Situation::default(),
            activation,
        }
    }

    #[test]
    fn threshold_and_refractory_period_gate_broadcasts() {
        let mut gw = GlobalWorkspace::new(&GlobalWorkspaceConfig {
            activation_threshold: 0.5,
            refractory_cycles: 2,
        })
        .unwrap();
        let mut fired = vec![];
        for step in 0..7 {
            fired.push(gw.process(&[coalition(step, 1.0)]).is_some());
        }
        // Broadcast, then two refractory cycles, then broadcast again.
        assert_eq!(fired, [true, false, false, true, false, false, true]);
        assert!(
            gw.process(&[coalition(7, 0.4)]).is_none(),
            "below threshold"
        );
        let mut gw = GlobalWorkspace::new(&GlobalWorkspaceConfig {
            activation_threshold: 0.0,
            refractory_cycles: 0,
        })
        .unwrap();
        let b = gw
            .process(&[coalition(0, 0.2), coalition(0, 0.9), coalition(0, 0.9)])
            .unwrap();
        assert_eq!(b.activation, 0.9);
        assert!(
            gw.process(&[coalition(1, 0.2)]).is_some(),
            "no refractory period: every cycle"
        );
        assert_eq!(gw.broadcasts(), 2);
    }
}
