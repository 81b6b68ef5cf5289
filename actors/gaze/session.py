"""One run of the full gaze swarm on a scenario, in virtual time, and what it did.

The swarm is exactly the one ``configs/gaze.toml`` describes (the same actors,
integrator, executer and servo line as a live run); only the scenario player's
input is swapped for the scenario given, and the run's outputs are taken from
the bus: the robot's head pose from the joint states the executer published
(the robot's kinematics, at the executer's stamps), and the motor plans'
intentionality as the integrator's traces recorded it.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from actors.robovie.kinematics import HeadKinematics
from actors.robovie.messages import JointState
from actors.robovie.model import RobovieModel
from actors.robovie.topics import JOINTS
from actors.scenario import Scenario
from eica_async import (
    ActorSpec,
    Category,
    ComponentRegistry,
    ConfigError,
    IntegratorTrace,
    Message,
    SwarmConfig,
    load_config,
    make_node,
    run,
)
from eica_async.lowlevel import raise_if_refused

from .run import GazeRun

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "gaze.toml"
PLAYER_KIND = "gaze.scenario_player"


def with_scenario(config: SwarmConfig, scenario: Scenario, noise_level: float,
                  noise_seed: int) -> SwarmConfig:
    """The config with its scenario player playing ``scenario`` (noisy at ``noise_level``)."""
    actors = []
    for spec in config.actors:
        if spec.kind == PLAYER_KIND:
            params = {**spec.params, "scenario": scenario, "noise_level": noise_level,
                      "noise_seed": noise_seed}
            spec = dataclasses.replace(spec, params=params)
        actors.append(spec)
    return config.replace(actors=tuple(actors))


def with_overrides(config: SwarmConfig, overrides: dict[str, Any]) -> SwarmConfig:
    """Set parameters by path: ``"<actor or component name>.<param>[.<sub>...]"``."""
    used: set[str] = set()
    actors = [_override_actor(a, overrides, used) for a in config.actors]
    unknown = set(overrides) - used
    if unknown:
        raise KeyError(f"no component parameter for overrides {sorted(unknown)}")
    return config.replace(actors=tuple(actors))


def _override_actor(spec: ActorSpec, overrides: dict[str, Any], used: set[str]) -> ActorSpec:
    params = _apply(spec.name, spec.params, overrides, used)
    comps = params.get("components")
    if isinstance(comps, list | tuple):
        params["components"] = [
            {**c, "params": _apply(str(c.get("name")), dict(c.get("params", {})), overrides,
                                   used)}
            for c in comps]
    return dataclasses.replace(spec, params=params)


def _apply(name: str, params: dict[str, Any], overrides: dict[str, Any],
           used: set[str]) -> dict[str, Any]:
    out = _deep_copy(params)
    for path, value in overrides.items():
        head, _, rest = path.partition(".")
        if head != name or not rest:
            continue
        node = out
        *parents, leaf = rest.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
        used.add(path)
    return out


def _deep_copy(d: dict[str, Any]) -> dict[str, Any]:
    return {k: _deep_copy(v) if isinstance(v, dict) else v for k, v in d.items()}


class _Outputs:
    """Collects the head pose and the plans' intentionality from the bus."""

    def __init__(self, kin: HeadKinematics) -> None:
        self.kin = kin
        self._neck: tuple[int, int, int] | None = None
        self.t: list[float] = []
        self.pos: list[tuple[float, float, float]] = []
        self.dir: list[tuple[float, float, float]] = []
        self.plan_t: list[float] = []
        self.intent: dict[str, list[float]] = {}

    def joints(self, _key: str, msg: Message) -> None:
        if not isinstance(msg, JointState):
            return
        if self._neck is None:
            iy, ip, ir = (msg.names.index(n) for n in ("neck_yaw", "neck_pitch", "neck_roll"))
            self._neck = (iy, ip, ir)
        iy, ip, ir = self._neck
        q = msg.positions.tolist()
        position, direction = self.kin.pose_of(q[iy], q[ip], q[ir])
        self.t.append(msg.stamp)
        self.pos.append(position)
        self.dir.append(direction)

    def trace(self, _key: str, msg: Message) -> None:
        if not isinstance(msg, IntegratorTrace):
            return
        self.plan_t.append(msg.stamp)
        n = len(self.plan_t)
        for e in msg.entries:
            series = self.intent.setdefault(e.source, [])
            series.extend([np.nan] * (n - 1 - len(series)))
            series.append(e.intentionality)


def _robot_model(config: SwarmConfig, registry: ComponentRegistry) -> Any:
    """The model file the config's executer drives (its kinematics give the head pose)."""
    for i, spec in enumerate(config.actors):
        if spec.kind == "robovie.executer":
            return registry.params_for(spec.kind, spec.params, config.file,
                                       f"actors[{i}]").model
    raise ConfigError(config.file, "actors", "a robovie.executer (the robot to measure)", "none")


def run_scenario(scenario: Scenario, *, config_path: str | Path = DEFAULT_CONFIG,
                 noise_level: float = 0.0, noise_seed: int = 0,
                 overrides: dict[str, Any] | None = None,
                 duration_s: float | None = None,
                 taps: dict[str, Callable[[str, Message], None]] | None = None) -> GazeRun:
    """Run the swarm on ``scenario``; ``taps`` subscribe extra handlers by key expression
    (under ``eica/<robot>/``) for diagnostics."""
    registry = ComponentRegistry.with_plugins()
    config = load_config(config_path, registry)
    config = with_scenario(config, scenario, noise_level, noise_seed)
    if overrides:
        config = with_overrides(config, overrides)
    duration = duration_s if duration_s is not None else len(scenario.positions) / scenario.rate_hz
    node = make_node(config, virtual=True, registry=registry)
    out = _Outputs(HeadKinematics(RobovieModel.load(_robot_model(config, registry))))
    bus = node.bus
    bus.transport.subscribe(bus.key(JOINTS.category, JOINTS.name), out.joints)
    bus.transport.subscribe(bus.key(Category.TRACE, "head"), out.trace)
    for keyexpr, handler in (taps or {}).items():
        bus.transport.subscribe(f"eica/{bus.robot}/{keyexpr}", handler)
    t0 = time.perf_counter()
    run(node.run, duration)
    raise_if_refused(node)  # a refused create: this is not the configured swarm's run
    wall = time.perf_counter() - t0
    n = len(out.plan_t)
    intent = {k: np.array(v + [np.nan] * (n - len(v))) for k, v in out.intent.items()}
    return GazeRun(scenario.name, noise_level, int(scenario.meta.get("seed", -1)),
                   np.array(out.t), np.array(out.pos).reshape(-1, 3),
                   np.array(out.dir).reshape(-1, 3), np.array(out.plan_t), intent,
                   float(duration), wall)
