//! A validated graph resolved to a schedule: the data edges of one cycle in topological
//! order, from the environment's frame to the output wired to its motor input, which closes
//! the loop. Every per-cycle output of the graph is a slot; every module reads its inputs
//! from slots and writes its outputs to its own.

use lida_graph::{Graph, PortRef};
use std::sync::Arc;

/// One module's turn in a cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// Its instance (index in the graph's instances).
    pub instance: usize,
    /// Per input port of its kind (in the port table's order): the slots it reads, in the
    /// graph's order of its sources.
    pub inputs: Vec<Vec<usize>>,
    /// Its first output slot; its outputs take the slots from there, in port order.
    pub outputs: usize,
    /// How many outputs it writes.
    pub output_count: usize,
}

/// Why a graph has no in-process schedule.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ScheduleError {
    /// An external component runs as its own command: the graph runs launched.
    #[error("`{0}` is an external component: it runs as its own command, not in process")]
    External(String),
    /// No output feeds the environment's motor input (cannot happen in a resolved graph).
    #[error("nothing is wired to the environment's motor input")]
    Open,
    /// Instances that never get all their inputs (cannot happen in a resolved graph).
    #[error("`{0}` is on a loop that does not pass through the environment")]
    Loop(String),
}

/// The schedule of a graph's cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// Each slot's output, by slot (shared with the cycle's messages for recorders).
    pub ports: Arc<Vec<PortRef>>,
    /// The modules in the order they run.
    pub steps: Vec<Step>,
    /// The slot of the environment's frame.
    pub frame: usize,
    /// The slot wired to the environment's motor input (the SMS's output in the paper's
    /// graph): it closes the cycle.
    pub motor: usize,
}

impl Schedule {
    /// The schedule of `graph`: its per-cycle outputs as slots (in the graph's order), and its
    /// modules in topological order (the graph's order among those ready together).
    pub fn of(graph: &Graph) -> Result<Self, ScheduleError> {
        if let Some((instance, _)) = graph.externals().next() {
            return Err(ScheduleError::External(instance.name.clone()));
        }
        let mut ports = Vec::new();
        let mut first = Vec::with_capacity(graph.instances.len());
        for instance in &graph.instances {
            first.push(ports.len());
            for output in instance.outputs.iter().filter(|o| o.per_cycle) {
                ports.push(PortRef {
                    component: instance.name.clone(),
                    port: output.port.clone(),
                });
            }
        }
        let slot_of = |from: &PortRef| ports.iter().position(|p| p == from);
        let environment = graph
            .instances
            .iter()
            .position(|i| i.kind().is_some_and(|k| k.owns_time()))
            .ok_or(ScheduleError::Open)?;
        let frame = first[environment];
        let motor = graph
            .command_source()
            .and_then(|from| slot_of(from))
            .ok_or(ScheduleError::Open)?;
        let order = topological(graph, environment)?;
        let steps = order
            .into_iter()
            .map(|i| {
                let instance = &graph.instances[i];
                let kind = instance.kind().ok_or(ScheduleError::Open)?;
                let inputs = kind
                    .inputs()
                    .map(|spec| {
                        instance
                            .inputs
                            .iter()
                            .filter(|input| input.port == spec.name)
                            .filter_map(|input| slot_of(&input.from))
                            .collect()
                    })
                    .collect();
                Ok(Step {
                    instance: i,
                    inputs,
                    outputs: first[i],
                    output_count: instance.outputs.iter().filter(|o| o.per_cycle).count(),
                })
            })
            .collect::<Result<_, ScheduleError>>()?;
        Ok(Self {
            ports: Arc::new(ports),
            steps,
            frame,
            motor,
        })
    }

    /// How many slots a cycle fills.
    pub fn slots(&self) -> usize {
        self.ports.len()
    }
}

/// Every instance but the environment, each after the instances it reads (the environment's
/// outputs are there from the start of a cycle); among the ready ones, the graph's order.
fn topological(graph: &Graph, environment: usize) -> Result<Vec<usize>, ScheduleError> {
    let n = graph.instances.len();
    let mut done = vec![false; n];
    done[environment] = true;
    let mut order = Vec::with_capacity(n.saturating_sub(1));
    while order.len() + 1 < n {
        let ready = (0..n).find(|&i| {
            !done[i]
                && graph.instances[i].inputs.iter().all(|input| {
                    graph
                        .instances
                        .iter()
                        .position(|j| j.name == input.from.component)
                        .is_some_and(|j| done[j])
                })
        });
        let Some(i) = ready else {
            let stuck = (0..n).find(|&i| !done[i]).unwrap_or(environment);
            return Err(ScheduleError::Loop(graph.instances[stuck].name.clone()));
        };
        done[i] = true;
        order.push(i);
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_graph_runs_in_data_flow_order_and_closes_at_the_sms() {
        let graph = lida_config::default_graph().config;
        let schedule = Schedule::of(&graph).unwrap();
        let names: Vec<&str> = schedule
            .steps
            .iter()
            .map(|s| graph.instances[s.instance].name.as_str())
            .collect();
        assert_eq!(
            names,
            [
                "sensory_memory",
                "pam",
                "csm",
                "attention",
                "global_workspace",
                "procedural_memory",
                "action_selection",
                "sms"
            ]
        );
        assert_eq!(
            schedule.ports[schedule.frame].to_string(),
            "environment/frame"
        );
        assert_eq!(schedule.ports[schedule.motor].to_string(), "sms/output");
        let sms = schedule.steps.last().unwrap();
        let reads: Vec<Vec<String>> = sms
            .inputs
            .iter()
            .map(|slots| {
                slots
                    .iter()
                    .map(|&s| schedule.ports[s].to_string())
                    .collect()
            })
            .collect();
        assert_eq!(
            reads,
            [
                vec!["sensory_memory/data"],
                vec!["global_workspace/broadcast"],
                vec!["action_selection/behaviour"]
            ]
        );
    }
}
