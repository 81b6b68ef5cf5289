"""The golden recordings in tests/data: what each is, and how it is made.

Each is a virtual-time recording of a swarm config, small enough for the
repository (a few hundred KB). The gaze recordings play the motion capture at
a fifth of its rate (92 Hz instead of 460 Hz): the markers are most of a
recording's bytes and cannot be compressed (float noise in the low bits), and
92 Hz still gives the Human-Head (50 Hz) a fresh frame at every tick. A test
replays a golden recording through ``golden_config(name)``, the config it was
made with.

Regenerate them (after an intended change of behaviour) with

    .venv/bin/python tests/data/make_golden.py
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from eica_async import ComponentRegistry, SwarmConfig, load_config, run
from eica_async.record import record

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
PLAYER_KIND = "gaze.scenario_player"


@dataclasses.dataclass(frozen=True, slots=True)
class Golden:
    name: str            # file name in tests/data
    config: str          # config file, relative to the checkout
    duration_s: float    # virtual seconds recorded
    player_rate_hz: float | None = None  # the scenario player's rate (None: the config's)

    @property
    def path(self) -> Path:
        return DATA / self.name


GOLDEN = {
    g.name: g for g in (
        Golden("gaze-builtin1-6s.mcap", "configs/gaze.toml", 6.0, player_rate_hz=92.0),
        Golden("example-6s.mcap", "configs/example.toml", 6.0),
    )
}


def golden_config(name: str, registry: ComponentRegistry | None = None,
                  config_path: str | Path | None = None) -> SwarmConfig:
    """The config golden ``name`` was made with (or ``config_path``, e.g. a distributed
    variant, with the same changes)."""
    g = GOLDEN[name]
    registry = registry or ComponentRegistry.with_plugins()
    config = load_config(config_path or ROOT / g.config, registry)
    if g.player_rate_hz is None:
        return config
    actors = tuple(dataclasses.replace(a, rate_hz=g.player_rate_hz) if a.kind == PLAYER_KIND
                   else a for a in config.actors)
    return config.replace(actors=actors)


def make(name: str) -> int:
    """Record golden ``name`` afresh; returns the number of messages."""
    g = GOLDEN[name]
    registry = ComponentRegistry.with_plugins()
    count: int = run(record, golden_config(name, registry), registry, g.path, g.duration_s,
                     True)
    return count


def main() -> None:
    for name, g in GOLDEN.items():
        count = make(name)
        print(f"{g.path.relative_to(ROOT)}: {count} messages, {g.path.stat().st_size} bytes")
