"""`eica scenario ...`: generate, import and inspect scenario files.

The runtime's CLI frame calls `register(subparsers)`; each subcommand sets `func`, a handler
taking the parsed arguments and returning an exit code: 0, or 2 after a one-line error (a bad
file, mapping or argument: nothing written).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from actors.scenario.format import read_scenario, write_scenario
from actors.scenario.generator import builtin_scenario, generate_for_seed
from actors.scenario.importers import import_c3d, import_csv, import_head_pose
from actors.scenario.metrics import Tolerances, angle_to
from actors.scenario.model import Scenario
from actors.scenario.params import DEFAULT_CONFIG, load_config
from eica_async import EicaError
from eica_async.commands import positive


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add `scenario` with its subcommands to a parent parser's subparsers."""
    scenario = subparsers.add_parser("scenario", help="explanation scenarios (MCAP files)")
    sub = scenario.add_subparsers(dest="scenario_command", required=True)

    gen = sub.add_parser("generate", help="write a synthetic explanation scenario")
    which = gen.add_mutually_exclusive_group(required=True)
    which.add_argument("--seed", type=int, help="a scenario whose script is drawn from SEED")
    which.add_argument("--builtin", type=int, metavar="K", help="built-in scenario K (1..6)")
    gen.add_argument("--duration", type=positive, metavar="S",
                     help="seconds (default: drawn from the seed / the built-in's)")
    gen.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="scenario.toml")
    gen.add_argument("--out", type=Path, required=True, metavar="FILE")
    gen.set_defaults(func=_generate)

    imp = sub.add_parser("import", help="convert a C3D, CSV or head-pose recording to a "
                                        "scenario")
    imp.add_argument("--format", choices=("c3d", "csv", "headpose"), required=True,
                     help="headpose: a tracker's head-pose export (see [head_pose])")
    imp.add_argument("--mapping", type=Path, required=True, metavar="FILE",
                     help="marker-mapping TOML (see actors/scenario/importers.py)")
    imp.add_argument("input", type=Path, metavar="INPUT")
    imp.add_argument("--out", type=Path, required=True, metavar="FILE")
    imp.set_defaults(func=_import)

    info = sub.add_parser("info", help="print a summary of a scenario file")
    info.add_argument("file", type=Path, metavar="FILE")
    info.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="scenario.toml")
    info.set_defaults(func=_info)


# Errors (EicaError) go up to eica's main, which reports them as for every command:
# "eica: ..." on one line, exit 2.
def _generate(args: argparse.Namespace) -> int:
    cfg = load_config(args.config)
    if args.builtin is not None:
        scenario = builtin_scenario(args.builtin - 1, cfg)
        if args.duration is not None:
            raise EicaError("--duration cannot change a built-in scenario")
    else:
        scenario = generate_for_seed(args.seed, args.duration, cfg)
    write_scenario(args.out, scenario)
    print(f"wrote {args.out} ({scenario.name}, {scenario.duration_s:.1f} s)")
    return 0


def _import(args: argparse.Namespace) -> int:
    importer = {"c3d": import_c3d, "csv": import_csv, "headpose": import_head_pose}[args.format]
    scenario = importer(args.input, args.mapping)
    write_scenario(args.out, scenario)
    print(f"wrote {args.out} ({scenario.n_frames} frames at {scenario.rate_hz:g} Hz; "
          f"{speech_line(scenario)})")
    moved = scenario.meta.get("robot_in_recording")
    if moved:
        print(f"moved into the robot's frame: its base at {moved['position']} facing "
              f"{moved['yaw_deg']:g} deg in the recording (scene.robot_position, robot_yaw_deg)")
    return 0


def speech_line(s: Scenario) -> str:
    """Where the Speaking percept of a run on `s` comes from, in a few words."""
    if s.speech_source == "annotation":
        return (f"speaking from the {len(s.utterances)} utterance annotations "
                "(speech.source = annotation)")
    return f"speaking from the sound ({s.sound.duration_s:.1f} s at {s.sound.rate_hz} Hz)"


def _info(args: argparse.Namespace) -> int:
    scenario = read_scenario(args.file)
    tolerances = Tolerances.from_config(load_config(args.config).metrics)
    size = args.file.stat().st_size
    print("\n".join(summary_lines(scenario, tolerances, size)))
    return 0


def summary_lines(s: Scenario, tolerances: Tolerances, file_bytes: int | None = None) -> list[str]:
    """A human-readable summary of a scenario."""
    speaking = float(s.speaking(s.times).mean()) if s.n_frames else 0.0
    lines = [
        f"name          {s.name}",
        f"duration      {s.duration_s:.1f} s, {s.n_frames} frames at {s.rate_hz:g} Hz",
        f"markers       {len(s.marker_names)}, {100 * s.valid.mean():.1f}% of samples valid",
        f"sound         {s.sound.rate_hz} Hz, {s.sound.duration_s:.1f} s" if len(s.sound.samples)
        else "sound         none",
        f"utterances    {len(s.utterances)} (speaking {100 * speaking:.1f}% of the time)",
        f"speech        {speech_line(s)}",
        f"confirming    {len(s.confirming)}",
        f"seed          {s.meta.get('seed', '-')}",
    ]
    if file_bytes is not None:
        lines.append(f"file          {file_bytes / 1e6:.1f} MB")
    if s.head_track is not None:
        t = s.head_track
        lines.append(f"head pose     from a tracker: {len(t.times)} poses, "
                     f"{100 * float(t.valid.mean()) if len(t.times) else 0:.1f}% with a face")
    if s.gaze_truth is not None:
        g = s.gaze_truth
        lines.append(f"gaze truth    annotated targets over {100 * float(g.annotated.mean()):.1f}% "
                     f"of the time ({', '.join(g.target_names)})")
    elif s.truth is None:
        lines.append("gaze truth    none: scored against the recording's own head pose")
    moved = s.meta.get("robot_in_recording")
    if moved:
        lines.append(f"robot         base at {moved['position']}, yaw {moved['yaw_deg']:g} deg "
                     "in the recording (moved into the robot's frame)")
    if s.truth is not None:
        ang = angle_to(s.truth.position.astype(np.float64),
                       s.truth.line_of_sight.astype(np.float64), s.scene.robot_face)
        looking = 100 * float(np.mean(ang <= tolerances.face))
        lines.append(f"truth         explainer looks at the robot {looking:.1f}% of the time")
    return lines
