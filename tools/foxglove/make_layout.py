"""Writes lida-layout.json, the Foxglove layout of a lida run, with the Foxglove SDK's own
layout model (PyPI `foxglove-sdk`, `foxglove.layouts`): a 3D panel on the arena scene
(`/lida/scene`, fixed frame `arena`), plots of β and of the reward per FSM (`/lida/fsm/<name>`),
of the box distance per trial (`/lida/trial`), of Q before and after the pusher's updates, and
of each component's metrics (`/lida/metrics`, one sample per component per second: processing
time p99, input wait p50, CPU).

Usage: make_layout.py [OUT.json]   (default: lida-layout.json beside this file). A test checks
that the shipped file is what this script writes.
"""

import pathlib
import sys

import foxglove.layouts as fl

# The FSMs of the shipped agents (agent_configs/base.toml, `priority`).
FSMS = ["unwedger", "pusher", "finder"]
# The instances of the paper's graph (agent_configs/graphs/lida_cycle.toml).
COMPONENTS = [
    "environment", "sensory_memory", "pam", "csm", "attention", "global_workspace",
    "procedural_memory", "action_selection", "sms",
]


def per_component(field):
    return [(f'/lida/metrics{{component=="{c}"}}.{field}', c) for c in COMPONENTS]


def plot(title, paths, x_axis="timestamp"):
    series = [fl.PlotSeries(value=value, label=label, enabled=True) for value, label in paths]
    config = fl.PlotConfig(paths=series, show_legend=True, x_axis_val=x_axis)
    return fl.PlotPanel(title=title, config=config)


def layout():
    arena = fl.ThreeDeePanel(
        title="arena",
        config=fl.ThreeDeeConfig(
            fixed_frame="arena",
            follow_mode="follow-none",
            topics={
                "/lida/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            },
        ),
    )
    beta = plot("β per FSM", [(f"/lida/fsm/{f}.update.beta", f) for f in FSMS])
    reward = plot("reward per FSM", [(f"/lida/fsm/{f}.reward", f) for f in FSMS])
    q = plot(
        "pusher Q before / after",
        [("/lida/fsm/pusher.update.q_before", "Q before"), ("/lida/fsm/pusher.update.q_after", "Q after")],
    )
    distance = plot(
        "box distance per trial (m)",
        [("/lida/trial.metrics.box_distance_m", "box distance")],
        x_axis="index",
    )
    column = fl.SplitContainer(
        direction="column",
        items=[fl.SplitItem(content=p) for p in (beta, reward, q, distance)],
    )
    processing = plot("processing p99 per component (s)", per_component("processing.p99_s"))
    wait = plot("input wait p50 per component (s)", per_component("wait.p50_s"))
    cpu = plot("CPU per component's process (%)", per_component("cpu_percent"))
    metrics = fl.SplitContainer(
        direction="column",
        items=[fl.SplitItem(content=p) for p in (processing, wait, cpu)],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=1, content=arena),
                fl.SplitItem(proportion=1, content=column),
                fl.SplitItem(proportion=1, content=metrics),
            ],
        )
    )


if __name__ == "__main__":
    out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(__file__).with_name("lida-layout.json")
    out.write_text(layout().to_json() + "\n")
