"""The Foxglove layout shipped with the repository (``config/foxglove/pm5dof.json``), written with Foxglove's own
layout classes (``foxglove.layouts``): the same layout live (``scripts/run.sh --view``) and on a bag.

Left, the 3D panel on ``scene`` in the base frame; right, from the top: the tracking error per coordinate, the
leg forces the plant applied, the law in use and the plant's status (an indicator, and its last report), and the
controller's parameters (live: set ``controller`` there to switch the law).

``python -m pm5dof_view.layout`` writes it again (``--namespace`` for a graph outside /pm5dof);
``tests/view/test_layout.py`` checks the shipped file is what this writes.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pm5dof_graph.messages import FRAME
from pm5dof_graph.topics import COORDINATES, DEFAULT_NAMESPACE, resolve

COLOURS = ("#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f")
STATUS = ((0, "starting", "#9e9e9e"), (1, "running", "#59a14f"), (2, "finished", "#4e79a7"),
          (3, "stopped", "#e15759"), (4, "interrupted", "#f28e2b"))  # pm5dof_msgs/PlantDiagnostics


def layout(namespace: str = DEFAULT_NAMESPACE):
    """The layout, as a ``foxglove.layouts.Layout``."""
    import foxglove.layouts as fl

    def topic(name: str) -> str:
        return resolve(name, namespace)

    def series(path: str, labels) -> list:
        return [fl.PlotSeries(value=f"{path}[{i}]", label=label, color=COLOURS[i], enabled=True,
                              timestamp_method="headerStamp") for i, label in enumerate(labels)]

    scene = fl.ThreeDeePanel(title="the machine", config=fl.ThreeDeeConfig(
        follow_tf=FRAME, fixed_frame=FRAME,
        camera_state=fl.ThreeDeeCameraState(distance=2.4, perspective=True, phi=70.0, theta_offset=30.0,
                                            target=(0.0, 0.0, -0.5)),
        topics={topic("scene"): fl.BaseRendererRosMarkerTopicSettings(visible=True)}))
    error = fl.PlotPanel(title="tracking error q_d - q (m, rad)", config=fl.PlotConfig(
        paths=series(f"{topic('tracking_error')}.error", [f"{c} error" for c in COORDINATES]), show_legend=True))
    forces = fl.PlotPanel(title="leg forces applied (N)", config=fl.PlotConfig(
        paths=series(f"{topic('plant_input')}.force", [f"F{i + 1}" for i in range(5)]), show_legend=True))
    legs = fl.PlotPanel(title="leg lengths as reported, joint_states (m)", config=fl.PlotConfig(
        paths=series(f"{topic('joint_states')}.position", [f"L{i + 1}" for i in range(5)]), show_legend=True))
    law = fl.RawMessagesPanel(title="law in use", config=fl.RawMessagesConfig(
        topic_path=f"{topic('command')}.controller", font_size=16))
    plant = fl.IndicatorPanel(title="plant", config=fl.IndicatorConfig(
        path=f"{topic('diagnostics')}.status", style="background",
        rules=[fl.IndicatorRule(raw_value=str(value), operator="=", color=colour, label=label)
               for value, label, colour in STATUS],
        fallback_color="#9e9e9e", fallback_label="no report yet"))
    report = fl.RawMessagesPanel(title="plant report", config=fl.RawMessagesConfig(topic_path=topic("diagnostics")))
    parameters = fl.ParametersPanel(title="controller parameters (live)")

    def column(*items):
        return fl.SplitContainer(direction="column", items=[fl.SplitItem(proportion=p, content=c) for c, p in items])

    right = column((error, 3), (forces, 3), (legs, 3),
                   (fl.SplitContainer(direction="row", items=[fl.SplitItem(proportion=1, content=law),
                                                              fl.SplitItem(proportion=1, content=plant)]), 1),
                   (report, 2), (parameters, 2))
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=scene), fl.SplitItem(proportion=2, content=right)]))


def layout_json(namespace: str = DEFAULT_NAMESPACE) -> str:
    """The layout's JSON text, indented (the shipped file's)."""
    import json

    return json.dumps(json.loads(layout(namespace).to_json()), indent=2) + "\n"


def main(argv=None) -> int:
    from pm5dof_graph.params import config_dir

    parser = argparse.ArgumentParser(prog="python -m pm5dof_view.layout", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--namespace", default=DEFAULT_NAMESPACE)
    parser.add_argument("--out", type=Path, default=None, help="default config/foxglove/pm5dof.json")
    args = parser.parse_args(argv)
    out = args.out or config_dir() / "foxglove" / "pm5dof.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(layout_json(args.namespace))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
