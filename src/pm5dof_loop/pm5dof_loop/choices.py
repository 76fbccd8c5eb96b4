"""A run's choices (the options of ``scripts/run.sh``, a study's point, ``simulate_scenario``'s arguments) as the
params-file sections that carry them to the nodes: one mapping, used by the launcher, the studies and the plain
loop alike, so the same choice always lands on the same parameter of the same node.

A choice left ``None`` is config/'s value (nothing is written for it).
"""
from __future__ import annotations

from dataclasses import dataclass

from pm5dof_graph.params import Sections

from .graph import CONTROLLER, ESTIMATOR, PLANT, TRAJECTORY


def merge_values(into: dict, more: dict) -> None:
    """``more``'s values into ``into``, nested mappings merged key by key (later wins)."""
    for key, value in more.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            merge_values(into[key], value)
        else:
            into[key] = value


@dataclass(frozen=True)
class RunChoices:
    controller: str | None = None          # controller: controller
    signal: str | None = None              # every node: scenario.signal (a name of config/signals/ or a file)
    switches: tuple[str, ...] | None = None  # controller: switches, each "TIME:LAW" (() for none)
    kp: float | None = None                # controller: kp
    kv: float | None = None                # controller: kv
    fk: str | None = None                  # fk: method
    mirror: bool | None = None             # fk: mirror (False: --fk-one-pass)
    seed: int | None = None                # plant: disturbance.seed
    plant: str | None = None               # plant: plant (the physics: pm5dof_plant.physics)
    omega: float | None = None             # trajectory: signal.omega (a sinusoid's)
    feed: float | None = None              # trajectory: signal.feed (a tool path's)
    mode: str | None = None                # every node: mode
    duration: float | None = None          # every node: duration
    start_timeout: float | None = None     # every node: start_timeout
    preflight_checked: bool = False        # trajectory: the launcher has checked the signal over the whole run

    def sections(self, extra=None) -> Sections:
        """The params-file sections of these choices (``{"/**/controller": {"ros__parameters": {...}}}``), with
        ``extra`` sections of the launcher's own (the live view's address)."""
        every = {"mode": self.mode, "duration": None if self.duration is None else float(self.duration),
                 "start_timeout": None if self.start_timeout is None else float(self.start_timeout)}
        fk, controller, plant, trajectory = (f"/**/{node}" for node in (ESTIMATOR, CONTROLLER, PLANT, TRAJECTORY))
        by_node: dict[str, dict] = {"/**": {key: value for key, value in every.items() if value is not None},
                                    fk: {}, controller: {}, plant: {}, trajectory: {}}
        if self.signal is not None:
            by_node["/**"]["scenario"] = {"signal": self.signal}
        if self.preflight_checked:
            by_node[trajectory]["preflight_checked"] = True
        if self.fk is not None:
            by_node[fk]["method"] = self.fk
        if self.mirror is not None:
            by_node[fk]["mirror"] = bool(self.mirror)
        if self.controller is not None:
            by_node[controller]["controller"] = self.controller
        if self.switches is not None:
            by_node[controller]["switches"] = ",".join(self.switches)
        if self.kp is not None:
            by_node[controller]["kp"] = float(self.kp)
        if self.kv is not None:
            by_node[controller]["kv"] = float(self.kv)
        if self.seed is not None:
            by_node[plant]["disturbance"] = {"seed": int(self.seed)}
        if self.plant is not None:
            by_node[plant]["plant"] = self.plant
        if self.omega is not None:
            by_node[trajectory].setdefault("signal", {})["omega"] = float(self.omega)
        if self.feed is not None:
            by_node[trajectory].setdefault("signal", {})["feed"] = float(self.feed)
        for section, entries in (extra or {}).items():
            merge_values(by_node.setdefault(section, {}), entries["ros__parameters"])
        return Sections({section: {"ros__parameters": values} for section, values in by_node.items() if values})
