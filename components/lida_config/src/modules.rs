//! Every module of the agent, built from the agent and world configs. Building is also how the
//! agent config is validated: a module rejects what it cannot use, naming the field.

use lida_action::{ActionSelection, ProceduralMemory};
use lida_core::config::{AgentConfig, WorldConfig};
use lida_core::{BitLayout, InvalidConfig};
use lida_perception::{
    AttentionCodelet, CurrentSituationalModel, GlobalWorkspace, Pam, SensoryMemory,
};
use lida_sms::{PolicyRegistry, SensoryMotorSystem};

/// The modules of one agent, not yet wired.
#[derive(Debug)]
pub struct AgentModules {
    /// Sensory Memory.
    pub sensory_memory: SensoryMemory,
    /// Feature detectors and PAM.
    pub pam: Pam,
    /// The Current Situational Model with its structure-building codelets.
    pub csm: CurrentSituationalModel,
    /// The whole-situation attention codelet.
    pub attention: AttentionCodelet,
    /// The Global Workspace.
    pub workspace: GlobalWorkspace,
    /// Procedural Memory.
    pub procedural_memory: ProceduralMemory,
    /// Action Selection.
    pub action_selection: ActionSelection,
    /// The Sensory Motor System.
    pub sms: SensoryMotorSystem,
}

/// The SMS's behaviour is one a scheme of Procedural Memory instantiates.
pub fn check_behaviour(
    agent: &AgentConfig,
    procedural_memory: &ProceduralMemory,
) -> Result<(), InvalidConfig> {
    if procedural_memory
        .behaviours()
        .any(|b| b == agent.sms.behaviour)
    {
        return Ok(());
    }
    Err(InvalidConfig::unknown(
        "sms.behaviour",
        "behaviour (no scheme of procedural_memory instantiates it)",
        &agent.sms.behaviour,
        procedural_memory.behaviours(),
    ))
}

/// The bit layout a world's sensors give.
pub fn layout_of(world: &WorldConfig) -> BitLayout {
    let names: Vec<&str> = world
        .robot
        .sensors
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    BitLayout::from_sensor_names(&names)
}

impl AgentModules {
    /// Builds every module with the built-in learning-rate policies.
    pub fn build(
        agent: &AgentConfig,
        world: &WorldConfig,
        seed: u64,
    ) -> Result<Self, InvalidConfig> {
        Self::build_with(agent, world, seed, &PolicyRegistry::with_builtins())
    }

    /// Builds every module, resolving learning-rate policies in `registry`.
    pub fn build_with(
        agent: &AgentConfig,
        world: &WorldConfig,
        seed: u64,
        registry: &PolicyRegistry,
    ) -> Result<Self, InvalidConfig> {
        let layout = layout_of(world);
        let commands: Vec<&str> = world
            .robot
            .commands
            .iter()
            .map(|c| c.name.as_str())
            .collect();
        let csm = CurrentSituationalModel::new(&agent.perception, &layout)?;
        let structures = csm.structure_names().to_vec();
        let procedural_memory =
            ProceduralMemory::new(&agent.procedural_memory, &layout, &structures)?;
        check_behaviour(agent, &procedural_memory)?;
        Ok(Self {
            sensory_memory: SensoryMemory::new(),
            pam: Pam::new(&agent.perception, layout.len())?,
            attention: AttentionCodelet::new(&agent.attention)?,
            workspace: GlobalWorkspace::new(&agent.global_workspace)?,
            action_selection: ActionSelection::new(&agent.action_selection)?,
            sms: SensoryMotorSystem::new(
                &agent.sms,
                &layout,
                &structures,
                &commands,
                registry,
                seed,
            )?,
            csm,
            procedural_memory,
        })
    }
}
