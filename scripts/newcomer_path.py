"""The files a newcomer opens to follow one motion-capture frame from the scenario player
to a servo write (issue 14; how it is counted: docs/decisions/0143).

Each hop is the next piece of code the frame's data passes through (or that decides it
does: who steps an actor, who creates it), named by the symbol a reader jumps to. The
script finds the file that defines each symbol (``inspect.getsourcefile``; a symbol of
the compiled core counts its ``.pyi`` stub, the Rust is not opened) and counts the
distinct files, plus the config the swarm is started from. A hop lists the names it has
had (the servo line's classes were called bus), so one list measures either tree:

    python scripts/newcomer_path.py            # this checkout
    PYTHONPATH=/path/to/other/tree python scripts/newcomer_path.py
"""

from __future__ import annotations

import importlib
import inspect
import sys
from pathlib import Path

CONFIG = "configs/gaze.toml"

#: (what the reader is looking for, the symbols it may be named by)
HOPS: list[tuple[str, tuple[str, ...]]] = [
    ("the player publishes a marker frame", ("actors.gaze.player.ScenarioPlayer",)),
    ("the frame's topic", ("actors.gaze.topics.MARKERS",)),
    ("the frame's message type", ("actors.gaze.messages.MarkerFrame",)),
    ("publish, on the actor's context", ("eica_async.ActorContext",)),
    ("the message bus", ("eica_async.Bus",)),
    ("the transport that delivers it", ("transports.inproc.InProcTransport",)),
    ("the topic's key", ("eica_async.Topic",)),
    # (the second spelling is the flat layout's, split so that a rewrite leaves it be)
    ("who steps the next actor", ("eica_async._core.scheduler.VirtualScheduler",
                                  "eica_async" ".scheduler.VirtualScheduler")),
    ("Human-Head reads the frame", ("actors.gaze.perception.HumanHead",)),
    ("its logic", ("actors.gaze.headtracker.HeadTracker",)),
    ("its native kernel", ("eica_async._native",)),
    ("Gaze-Map reads the head pose", ("actors.gaze.perception.GazeMapProcess",)),
    ("Gaze-Map's logic", ("actors.gaze.gazemap.GazeMap",)),
    ("the gaze focus", ("actors.gaze.gazefocus.gaze_focus",)),
    ("the control processes", ("actors.gaze.steering.LookAtHumanProcess",)),
    ("their logic", ("actors.gaze.control.LookAtHuman",)),
    ("a process steers a plan", ("eica_async.Process",)),
    ("the motor plans", ("actors.gaze.plans.FollowFacePlan",)),
    ("their logic", ("actors.gaze.motorplans.FollowFace",)),
    ("the head's command channel", ("actors.robovie.topics.HEAD",)),
    ("act: a plan's action", ("eica_async.Action",)),
    ("the integrator", ("eica_async.ActionIntegrator",)),
    ("the executer's base", ("eica_async.Executer",)),
    ("Robovie's executer", ("actors.robovie.executer.RobovieExecuter",)),
    ("gaze angles to joints", ("actors.robovie.kinematics.HeadKinematics",)),
    ("the limits", ("actors.robovie.safety.SafetyGovernor",)),
    ("the backend writes goal positions", ("actors.robovie.hal.SimulatedServoBackend",
                                           "actors.robovie.hal.SimulatedBusBackend")),
    ("the master's write cycle", ("actors.robovie.master.LineMaster",
                                  "actors.robovie.master.BusMaster")),
    ("the serial link", ("actors.robovie.link.SerialLink",)),
    ("the servo's register", ("actors.robovie.servo.ServoBank",)),
    ("who creates the gaze actors", ("actors.gaze.steering.Setup",)),
    ("their kinds", ("actors.gaze.components",)),
    ("the node that builds the swarm", ("eica_async.Node",)),
]


def _resolve(name: str) -> object | None:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _file(obj: object) -> Path:
    if inspect.ismodule(obj) and not str(getattr(obj, "__file__", "")).endswith(".py"):
        return Path(str(obj.__file__)).with_name(obj.__name__.rpartition(".")[2] + ".pyi")
    target = obj if inspect.ismodule(obj) or inspect.isclass(obj) or inspect.isfunction(obj) \
        else None
    if target is None:  # a Topic or another instance: the module that defines it
        raise TypeError
    return Path(inspect.getsourcefile(target) or "")  # type: ignore[arg-type]


def main() -> int:
    import eica_async

    root = Path(eica_async.__file__).resolve().parents[1]
    seen: list[str] = []
    for what, names in HOPS:
        for name in names:
            obj = _resolve(name)
            if obj is None:
                continue
            try:
                path = _file(obj)
            except TypeError:
                module = importlib.import_module(name.rpartition(".")[0])
                path = Path(str(module.__file__))
            rel = path.resolve().relative_to(root).as_posix()
            new = rel not in seen
            if new:
                seen.append(rel)
            print(f"{'+' if new else ' '} {rel:42} {what} ({name})")
            break
        else:
            print(f"! {'(not found)':42} {what} {names}", file=sys.stderr)
            return 1
    print(f"+ {CONFIG:42} the config the swarm starts from")
    print(f"{len(seen) + 1} files")
    return 0


if __name__ == "__main__":
    sys.exit(main())
