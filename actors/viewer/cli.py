"""``eica view FILE.mcap [--out FILE.rrd]`` (registered under ``eica.commands``)."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from actors.scenario import Scenario
from eica_async import ComponentRegistry, EicaError, SwarmConfig, load_config
from eica_async.commands import positive
from eica_async.record import read_entries

from .behaviour import PLAYER_KIND, default_tolerances, scenario_of
from .rerun_view import write_rrd


def register(sub: Any) -> None:
    view = sub.add_parser("view", help="write a Rerun recording (.rrd) of an MCAP recording")
    view.add_argument("recording")
    view.add_argument("--out", default=None, help="the .rrd file (default: beside the MCAP)")
    view.add_argument("--config", default=None,
                      help="the swarm config naming the scenario, for the behaviour series "
                           "(default: the recording's own config file, if it is on disk)")
    view.add_argument("--marker-hz", type=positive, default=20.0,
                      help="marker frames per second drawn (the rest are skipped)")
    view.set_defaults(func=cmd_view)


def cmd_view(args: argparse.Namespace) -> int:
    out = args.out or str(Path(args.recording).with_suffix(".rrd"))
    scenario = tolerances = None
    scenario, why = _scenario(args.recording, args.config)
    if scenario is not None:
        tolerances = default_tolerances()
    stats = write_rrd(args.recording, out, marker_hz=args.marker_hz, scenario=scenario,
                      tolerances=tolerances, no_scenario=why)
    if stats.no_behaviours:
        print(f"no behaviour figures: {stats.no_behaviours}", file=sys.stderr)
    print(json.dumps(stats.as_dict()))
    return 0


def _scenario(recording: str, given: str | None) -> tuple[Scenario | None, str]:
    """The scenario the run played, for the behaviour series, or why there is none: from
    ``--config``, else from the recording's config file (its absolute path), else from the
    copy of the config the recording holds. The view goes on without one."""
    registry = ComponentRegistry.with_plugins()
    if given:  # the user's own choice: its errors are theirs to see (one line, exit 2)
        return _played(load_config(given, registry), given)
    meta = read_entries(recording)[1]
    path, text = meta.get("config_file", ""), meta.get("config", "")
    try:
        if path and Path(path).is_file():
            return _played(load_config(path, registry), path)
        if text:
            # the copy, read from a folder of its own: a base or a scenario file given
            # relative to the original folder is not found, and the reason says so
            with tempfile.TemporaryDirectory() as folder:
                copy = Path(folder) / (Path(path).name or "config.toml")
                copy.write_text(text, encoding="utf-8")
                return _played(load_config(copy, registry), f"the recorded copy of {path}")
    except (EicaError, OSError) as exc:
        return None, (f"the recording's config ({path or 'no file'}) gives no scenario: "
                      f"{exc}; give --config")
    return None, "the recording names no config file and holds no copy (give --config)"


def _played(config: SwarmConfig, name: str) -> tuple[Scenario | None, str]:
    if not any(a.kind == PLAYER_KIND for a in config.actors):
        return None, f"{name} has no scenario player, so no explainer to compare with"
    return scenario_of(config), ""
