"""lida's message bodies as Python classes, generated from lida's JSON schemas by
`lida-python-messages tools/components/schemas -o tools/python/lida_component/messages.py`.
Do not edit: re-run the command (a test checks that this file matches the schemas)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

from .types import Message

BitSet = int
"""A set of up to 64 boolean features, addressed by index."""

RunId = str
"""Identifier of one run. Namespaces everything a run touches (keys, services, files)."""


@dataclass
class Behaviour(Message):
    """A behaviour: instantiated by Procedural Memory, selected by Action Selection."""
    stamp: Stamp
    """The sensory cycle."""
    name: str
    """The behaviour's name (the motor plan the SMS executes for it)."""
    activation: float
    """Activation of the scheme that instantiated it."""


@dataclass
class Broadcast(Message):
    """The conscious broadcast (Global Workspace → SMS, → Procedural Memory)."""
    stamp: Stamp
    """The sensory cycle."""
    content: Situation
    """The winning coalition's content."""
    activation: float
    """The winning coalition's activation."""


@dataclass
class Coalition(Message):
    """A coalition an attention codelet brings to the Global Workspace."""
    stamp: Stamp
    """The sensory cycle."""
    codelet: str
    """Name of the attention codelet that formed it."""
    content: Situation
    """The content brought to consciousness."""
    activation: float
    """Activation with which it competes."""


@dataclass
class MotorCommand(Message):
    """A motor command (SMS → environment). Index into the world's command list."""
    stamp: Stamp
    """The sensory cycle the command answers."""
    command: int
    """Index of the command in the world's command list."""
    fsm: int
    """Index (in priority order) of the FSM that issued it."""


@dataclass
class Percept(Message):
    """The PAM nodes that feature detectors activated (PAM → CSM). Node `i` is bit `i`."""
    stamp: Stamp
    """The sensory cycle."""
    nodes: int
    """Active PAM nodes."""


@dataclass
class Pose2(Message):
    """Pose of a body in the arena: position in metres, heading in radians (counter-clockwise
    from +x).
    """
    x: float
    """x in metres."""
    y: float
    """y in metres."""
    heading: float
    """Heading in radians."""


@dataclass
class RewardEvent(Message):
    """An immediate reward obtained by an FSM for a command (every selection mode earns rewards,
    only the learned one updates Q).
    """
    stamp: Stamp
    """The cycle whose broadcast cued it."""
    fsm: int
    """Index of the FSM in priority order."""
    reward: float
    """The reward."""
    update: Optional[Optional[RewardUpdate]] = None
    """The Q update, in the learned mode."""


@dataclass
class RewardUpdate(Message):
    """One reward update of an FSM's rewards database (eq. 1 of the paper), with the error memory
    its learning-rate policy computed β from, as it was before this error was added.
    """
    trial: int
    """Trial of the update (the cycle whose broadcast cued it)."""
    step: int
    """Step of the command being rewarded."""
    fsm: str
    """Name of the FSM that issued the command and learns from it."""
    state: int
    """That FSM's state when the command was chosen (its state bits, packed)."""
    command: str
    """Command name."""
    reward: float
    """Immediate reward from the FSM's reward schedule."""
    next_state: int
    """That FSM's state in the percepts that followed."""
    q_before: float
    """Q(x, m) before the update."""
    max_next_q: float
    """E(y) = max over commands of Q(y, m)."""
    delta: float
    """The reward error r + γE(y) − Q(x, m)."""
    beta: float
    """The learning rate used."""
    n: float
    """Errors in the memory β was computed from, before this one (a count, fractional under
    a decaying memory; written as an integer when it is one).
    """
    s: float
    """Sign switches in that memory before this error (as `n`)."""
    q_after: float
    """Q(x, m) after the update."""
    policy: str
    """Name of the learning-rate policy in force."""
    visits: int
    """Earlier updates of this entry (fsm, state, command), in this run."""


@dataclass
class SensorFrame(Message):
    """What the environment's sensors report at the end of a step (environment → Sensory Memory)."""
    stamp: Stamp
    """The sensory cycle."""
    bits: int
    """The sensor bits: NEAR/FAR per distance sensor, bump, stuck."""
    ranges: list[Optional[float]]
    """Distance to the nearest hit per distance sensor, in metres (`None`: nothing in range)."""
    robot: Pose2
    """The robot's pose when sensed."""
    boxes: Optional[list[Pose2]] = None
    """The boxes' poses when sensed, in world order (for viewers and recordings)."""


@dataclass
class SensoryData(Message):
    """The boolean array held by Sensory Memory (Sensory Memory → SMS dorsal stream, → FD/PAM)."""
    stamp: Stamp
    """The sensory cycle."""
    bits: int
    """The current bits."""


@dataclass
class Situation(Message):
    """The agent's understanding of the current situation (CSM → attention codelet): the active
    nodes and the node structures the structure-building codelets built over them.
    """
    nodes: int
    """Active PAM nodes."""
    structures: int
    """Structures built by structure-building codelets; bit `i` is the agent's `i`-th structure."""


@dataclass
class SmsCycle(Message):
    """What the SMS did in one cycle (SMS → environment, and anyone listening)."""
    stamp: Stamp
    """The sensory cycle."""
    broadcast: bool
    """Whether a conscious broadcast reached the SMS in this cycle."""
    command: Optional[Optional[MotorCommand]] = None
    """The motor command (none on a closing cycle or without a behaviour)."""
    reward: Optional[Optional[RewardEvent]] = None
    """The reward the previous command earned, cued by this cycle's broadcast."""


@dataclass
class Stamp(Message):
    """Where a message sits in a run. The environment owns time: it creates stamps and every
    downstream message copies the stamp of the frame it was computed from.
    """
    run_id: str
    """The run this message belongs to."""
    trial: int
    """Trial index, from 0."""
    step: int
    """Step within the trial, from 0. A trial of S steps has sensory cycles 0..=S: the last
    one only senses, so that the command of step S-1 gets its reward update.
    """
    virtual_ns: int
    """Virtual time since the start of the run, in nanoseconds. Monotonic across trials."""
    closing: Optional[bool] = None
    """The trial's closing cycle: the world is sensed and the last command rewarded, but no
    new command is issued.
    """


@dataclass
class SubstepFrame(Message):
    """The world after one physics substep (`environment/substeps`): the high-rate frame stream,
    `time.substeps` of them per applied command. Between processes it travels as a `RawFrame`
    (iceoryx2 or Zenoh bytes); recordings hold it as this JSON message.
    """
    stamp: Stamp
    """The cycle whose command is being applied."""
    substep: int
    """Physics substep within the step, from 0."""
    robot: Pose2
    """The robot's pose."""
    boxes: list[Pose2]
    """The boxes' poses, in world order."""


# The field types, set once every class exists (fields may name later classes).
Behaviour._spec = {'stamp': Stamp, 'name': 'str', 'activation': 'float'}
Behaviour._required = ('stamp', 'name', 'activation')
Broadcast._spec = {'stamp': Stamp, 'content': Situation, 'activation': 'float'}
Broadcast._required = ('stamp', 'content', 'activation')
Coalition._spec = {'stamp': Stamp, 'codelet': 'str', 'content': Situation, 'activation': 'float'}
Coalition._required = ('stamp', 'codelet', 'content', 'activation')
MotorCommand._spec = {'stamp': Stamp, 'command': 'int', 'fsm': 'int'}
MotorCommand._required = ('stamp', 'command', 'fsm')
Percept._spec = {'stamp': Stamp, 'nodes': 'int'}
Percept._required = ('stamp', 'nodes')
Pose2._spec = {'x': 'float', 'y': 'float', 'heading': 'float'}
Pose2._required = ('x', 'y', 'heading')
RewardEvent._spec = {'stamp': Stamp, 'fsm': 'int', 'reward': 'float', 'update': ('optional', RewardUpdate,)}
RewardEvent._required = ('stamp', 'fsm', 'reward')
RewardUpdate._spec = {'trial': 'int', 'step': 'int', 'fsm': 'str', 'state': 'int', 'command': 'str', 'reward': 'float', 'next_state': 'int', 'q_before': 'float', 'max_next_q': 'float', 'delta': 'float', 'beta': 'float', 'n': 'float', 's': 'float', 'q_after': 'float', 'policy': 'str', 'visits': 'int'}
RewardUpdate._required = ('trial', 'step', 'fsm', 'state', 'command', 'reward', 'next_state', 'q_before', 'max_next_q', 'delta', 'beta', 'n', 's', 'q_after', 'policy', 'visits')
SensorFrame._spec = {'stamp': Stamp, 'bits': 'int', 'ranges': ('list', ('optional', 'float',),), 'robot': Pose2, 'boxes': ('list', Pose2,)}
SensorFrame._required = ('stamp', 'bits', 'ranges', 'robot')
SensoryData._spec = {'stamp': Stamp, 'bits': 'int'}
SensoryData._required = ('stamp', 'bits')
Situation._spec = {'nodes': 'int', 'structures': 'int'}
Situation._required = ('nodes', 'structures')
SmsCycle._spec = {'stamp': Stamp, 'broadcast': 'bool', 'command': ('optional', MotorCommand,), 'reward': ('optional', RewardEvent,)}
SmsCycle._required = ('stamp', 'broadcast')
Stamp._spec = {'run_id': 'str', 'trial': 'int', 'step': 'int', 'virtual_ns': 'int', 'closing': 'bool'}
Stamp._required = ('run_id', 'trial', 'step', 'virtual_ns')
SubstepFrame._spec = {'stamp': Stamp, 'substep': 'int', 'robot': Pose2, 'boxes': ('list', Pose2,)}
SubstepFrame._required = ('stamp', 'substep', 'robot', 'boxes')
