"""The ``eica`` command. Application commands register through ``eica.commands``.

Each entry point of that group is a function ``register(subparsers)`` that adds
its sub-commands and sets ``func=handler`` (``handler(args) -> int``) on them.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import gc
import json
import os
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import anyio

from .._core import logs, runner
from .._core.config import SwarmConfig, TransportSpec, load_config
from .._core.errors import EicaError, EscalationError
from .._core.logs import configure_logging, get_logger
from .._core.plugins import of as plugin_entries
from .._core.transport import Transport, default_kind, importable, transport_class
from .argtypes import non_negative, positive

if TYPE_CHECKING:
    from .._core.node import Node
    from .._core.registry import ComponentRegistry
    from .._core.swarm import TraceWriter

log = get_logger("eica.cli")


def _components() -> ComponentRegistry:
    """Every component kind, for a command that loads a config (``eica router`` does not:
    the registry imports the actor base, the integrator and numpy)."""
    from .._core.registry import ComponentRegistry

    return ComponentRegistry.with_plugins()


def build_parser(plugins: bool | str = True) -> argparse.ArgumentParser:
    """``plugins``: which application commands (``eica.commands``) to add: all, none
    (False), or only the entry point of that name. Loading them all imports the whole
    application (the evaluation's matplotlib, the viewer's rerun: over a second), which
    ``eica node`` or ``eica router`` does not need."""
    parser = argparse.ArgumentParser(
        prog="eica", description="Run, deploy, record, replay and evaluate EICA swarms.",
        epilog="`eica COMMAND --help` for each command; docs/ in the checkout for the rest.")
    parser.add_argument("--log-level", default="warning", type=str.lower,
                        choices=("debug", "info", "warning", "error"))
    parser.add_argument("--log-json", action="store_true", default=None,
                        help="JSON log lines even on a terminal")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a swarm in this process")
    run.add_argument("config")
    run.add_argument("--virtual", action="store_true", help="virtual time, as fast as the CPU")
    run.add_argument("--duration", type=positive, default=None, help="seconds of (virtual) time")
    run.add_argument("--trace", default=None, help="write every executer command as JSON lines")
    run.add_argument("--group", default=None, help="run only this group of the config")
    run.add_argument("--quiet", action="store_true",
                     help="in real time, no status line each second")
    run.set_defaults(func=cmd_run)

    node = sub.add_parser("node", help="run one group of a config (one OS process of a swarm)")
    node.add_argument("config")
    node.add_argument("--group", required=True)
    node.add_argument("--duration", type=positive, default=None)
    node.add_argument("--trace", default=None)
    node.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                      help="listen here instead of where the config's transport settings "
                           "say, for this node (repeatable)")
    node.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                      help="connect here instead of where the config's transport settings "
                           "say, for this node (repeatable)")
    node.add_argument("--die-with-parent", type=int, default=None, metavar="PID",
                      help="stop (SIGTERM) when the parent process PID dies: eica launch sets it, "
                      "so no node outlives its launcher, even one killed with SIGKILL")
    node.add_argument("--clock-origin", type=float, default=None,
                      help="wall-clock instant (s since the epoch) node time counts from; "
                      "eica launch gives every node its own start so their times agree")
    node.add_argument("--follow-clock", action="store_true",
                      help="follow the replay time published on eica/<robot>/clock/replay")
    node.add_argument("--stats", default=None, help="write transport counters here at exit")
    node.add_argument("--end-code", type=int, default=0, metavar="N",
                      help="exit status when an actor ended the run (eica launch sets it to "
                           "tell that end from a crash or a signal)")
    node.set_defaults(func=cmd_node, virtual=False)

    launch = sub.add_parser("launch", help="start every group as a supervised child process")
    launch.add_argument("config")
    launch.add_argument("--router", nargs="?", const="", default=None, metavar="ENDPOINT",
                        help="also run the transport's router (default endpoint: where "
                             "the config's nodes connect)")
    launch.add_argument("--trace-dir", default=None, help="each group writes <group>.jsonl here")
    launch.add_argument("--stats-dir", default=None, help="each group writes <group>.json here")
    launch.add_argument("--follow-clock", action="store_true", help="passed to every node")
    launch.add_argument("--start-in", type=non_negative, default=0.0, metavar="S",
                        help="node time 0 is S seconds after launch, so that every group is "
                             "up before it (node time runs negative until then)")
    launch.add_argument("--duration", type=positive, default=None, metavar="S",
                        help="stop every group after S seconds (default: until Ctrl-C, "
                             "SIGTERM or an actor ends the run)")
    launch.set_defaults(func=cmd_launch)

    status = sub.add_parser("status", help="live actors across the network, with their figures")
    status.add_argument("config")
    status.add_argument("--wait", type=positive, default=2.5, help="seconds to listen")
    status.add_argument("--json", action="store_true")
    status.set_defaults(func=cmd_status)

    graph = sub.add_parser(
        "graph", help="the swarm's dataflow: actors, groups, rates, topics, the reflex path",
        description="Prints the graph a config runs (the components a Setup creates "
                    "included), after the same check a run makes at load.")
    graph.add_argument("config")
    graph.add_argument("--format", default="text",
                       choices=("text", "dot", "mermaid", "png", "svg"),
                       help="png and svg are drawn by Graphviz (Debian: graphviz)")
    graph.add_argument("--out", default=None,
                       help="write to this file (default: standard output)")
    graph.set_defaults(func=cmd_graph)

    rec = sub.add_parser("record", help="run a swarm and record every bus message as MCAP")
    rec.add_argument("config")
    rec.add_argument("--out", required=True)
    rec.add_argument("--overwrite", action="store_true",
                     help="replace --out if it exists (without it, an existing file is kept "
                          "and nothing runs)")
    rec.add_argument("--virtual", action="store_true")
    rec.add_argument("--duration", type=positive, default=None)
    rec.add_argument("--remote", action="store_true",
                     help="run only a recorder node on the config's transport (one that "
                          "crosses processes), recording eica/** from every machine")
    rec.add_argument("--foxglove-json", nargs="*", default=None, metavar="KEYEXPR",
                     help="also write these topics (default: state, percept, trace, command, "
                          "reflex) as JSON on json/<key> channels, which Foxglove decodes")
    rec.set_defaults(func=cmd_record)

    rep = sub.add_parser("replay", help="feed a recording's inputs into a fresh swarm",
                         description="Exit status: 0 when the outputs are the recorded ones "
                         "(identical, or within --tolerance), 1 when they differ or the "
                         "replay was stopped, 2 on a usage or input error.")
    rep.add_argument("recording")
    rep.add_argument("config")
    pace = rep.add_mutually_exclusive_group()
    pace.add_argument("--virtual", action="store_true", help="virtual time (the default)")
    pace.add_argument("--speed", type=positive, default=None, help="real time at this factor")
    rep.add_argument("--group", default=None,
                     help="with --speed: run only this group here and publish the replay "
                          "clock for the others (eica node --follow-clock)")
    rep.add_argument("--diff", action="store_true", help="report how the outputs differ")
    rep.add_argument("--inputs", nargs="+", default=["sensor"], help="input categories")
    rep.add_argument("--tolerance", type=non_negative, default=None, metavar="T",
                     help="also say whether the outputs are equal but for floats at most T "
                          "apart (|a-b| / max(1, |a|, |b|)): a recording made on another "
                          "CPU replays within ~1e-9, not bit for bit")
    rep.set_defaults(func=cmd_replay)

    params = sub.add_parser("params", help="every config key: type, default, unit, meaning",
                            description="The parameter reference, read from the code that "
                            "checks each key (docs/parameters.md is its output).")
    params.add_argument("kinds", nargs="*", metavar="KIND",
                        help="only these component kinds (default: the runtime's sections "
                             "and every kind this project ships)")
    params.set_defaults(func=cmd_params)

    bench = sub.add_parser("bench", help="benchmarks that print figures")
    bench_sub = bench.add_subparsers(dest="suite", required=True)
    core = bench_sub.add_parser("core", help="scheduler, bus, timers, reflex latency")
    core.add_argument("--json", action="store_true")
    core.add_argument("--seconds", type=positive, default=10.0, help="timer measurement length")
    core.set_defaults(func=cmd_bench_core)
    for ep in plugin_entries("eica.benches"):
        suite = bench_sub.add_parser(ep.name, help=f"benchmark: {ep.value}")
        suite.add_argument("--json", action="store_true")
        suite.set_defaults(func=cmd_bench_plugin, bench=ep)

    if plugins is not False:
        for ep in plugin_entries("eica.commands"):
            if plugins is True or ep.name == plugins:
                ep.load()(sub)
    return parser


BUILTIN_COMMANDS = frozenset({"run", "node", "launch", "status", "record", "replay", "graph",
                              "params", "bench"})


def _plugins_for(command: str | None) -> bool | str:
    """None for a built-in command, the entry point named like the command, else all (help,
    a mistyped command: argparse lists every command)."""
    if command in BUILTIN_COMMANDS:
        return False
    if command is not None and command in {ep.name for ep in plugin_entries("eica.commands")}:
        return command
    return True


def _command_of(argv: Sequence[str]) -> str | None:
    """The sub-command ``argv`` names (the first word that is not an option or its value)."""
    it = iter(argv)
    for word in it:
        if word == "--log-level":
            next(it, None)
        elif not word.startswith("-"):
            return word
    return None


def cmd_run(args: argparse.Namespace) -> int:
    registry = _components()
    config = load_config(args.config, registry)
    virtual = True if args.virtual else None
    if (args.virtual or config.clock.mode == "virtual") and args.duration is None:
        # no source ends a run by itself: it would run forever at full CPU, saying nothing
        raise EicaError("a virtual-time run needs --duration (seconds of virtual time)")
    config = in_one_process_if_virtual(config, args.virtual, args.group)
    return runner.run(_run_node, config, registry, virtual, args)


def in_one_process_if_virtual(config: SwarmConfig, virtual_flag: bool,
                              group: str | None) -> SwarmConfig:
    """A virtual-time run of a config whose groups talk across processes, as one process.

    Virtual time races ahead of a real network's delivery, so such a run would not be the
    same twice: its groups run here over the in-process bus instead (encoding every message,
    as between processes), and one line says so. One group alone cannot be run that way."""
    if not (virtual_flag or config.clock.mode == "virtual"):
        return config
    if not config.transport.cls.crosses_processes:
        return config
    kind = config.transport.resolved_kind
    if group is not None:
        raise EicaError(f"{config.file}: transport.kind is {kind!r}: one group "
                        "cannot run in virtual time (its peers would not keep to its clock); "
                        "leave out --group to run every group in this process, or run in "
                        "real time")
    local = default_kind()
    print(f"eica: virtual time: the groups of {config.file} ({', '.join(config.groups)}) run "
          f"in this process over the in-process bus, not over {kind}, so "
          "the run is the same every time", file=sys.stderr)
    stand_in = TransportSpec(kind=local,
                             settings={local: transport_class(local).stand_in_settings()})
    return dataclasses.replace(config, transport=stand_in)


def _crossing(config: SwarmConfig, what: str) -> type[Transport]:
    """The config's transport class, or one line saying ``what`` needs one that crosses
    processes (and which installed ones do)."""
    cls = config.transport.cls
    if cls.crosses_processes:
        return cls
    crossing = [k for k, c in importable()[0].items() if c.crosses_processes]
    raise EicaError(f"{config.file}: transport.kind is {config.transport.resolved_kind!r}; "
                    f"{what} needs a transport that crosses processes (installed: "
                    f"{', '.join(crossing) or 'none'})")


async def _run_node(config: object, registry: ComponentRegistry, virtual: bool | None,
                    args: argparse.Namespace) -> int:
    from .._core.config import SwarmConfig
    from .._core.node import raise_if_refused
    from .._core.swarm import TraceWriter, make_node, open_trace

    assert isinstance(config, SwarmConfig)
    node = make_node(config, virtual=virtual, group=args.group, registry=registry)
    await node.transport.start()  # before anything subscribes (zenoh needs its session)
    out = open_trace(args.trace)
    trace = TraceWriter(node, out) if out is not None else None
    try:
        async with anyio.create_task_group() as tg:
            await tg.start(runner.cancel_on_signals, tg.cancel_scope)
            if not node.clock.virtual and not args.quiet:
                tg.start_soon(_status_lines, node)
            await node.run(args.duration)
            tg.cancel_scope.cancel()
    finally:
        if trace is not None and out is not None:
            trace.close()
            out.close()
    raise_if_refused(node)
    _print_result(node)
    return 0


def status_line(node: Node, t0: float) -> str:
    from .._core.node import actor_status

    """What a real-time run is doing, in one line: its time, its actors and their health."""
    rows = [actor_status(node, h) for h in list(node.handles.values())]
    ticks = sum(r.ticks for r in rows)
    worst = [f"{k} {n}" for k, n in (("overruns", sum(r.overruns for r in rows)),
                                     ("restarts", sum(r.restarts for r in rows)),
                                     ("drops", sum(r.drops for r in rows)),
                                     ("refused", node.rejected_control)) if n]
    return (f"t {node.clock.now() - t0:7.1f} s  {len(rows)} actors  {ticks} steps  "
            + ("  ".join(worst) if worst else "healthy"))


async def _status_lines(node: Node) -> None:
    """One status line a second on stderr: redrawn in place on a terminal (rich), one
    line each second otherwise."""
    from rich.console import Console

    console = Console(stderr=True)
    t0 = node.clock.now()
    if console.is_terminal:
        with console.status(status_line(node, t0)) as shown:
            while True:
                await anyio.sleep(1.0)
                shown.update(status_line(node, t0))
    while True:
        await anyio.sleep(1.0)
        print(status_line(node, t0), file=sys.stderr, flush=True)


def _print_result(node: object) -> bool:
    """The result of an actor that ended the run, as one JSON line on standard output."""
    ended_by = getattr(node, "ended_by", None)
    if ended_by is None:
        return False
    print(json.dumps({"ended_by": ended_by, "node": getattr(node, "name", None),
                      "result": getattr(node, "result", None)}, default=str), flush=True)
    return True


def cmd_node(args: argparse.Namespace) -> int:
    if args.die_with_parent is not None:
        runner.die_with_parent(args.die_with_parent)
    # A forked child of `eica launch` starts on the config its launcher has just checked.
    launcher = sys.modules.get("eica_async._cli.launch")
    checked = launcher.checked_config(args.config) if launcher is not None else None
    if checked is not None:
        config, registry = checked
    else:
        registry = _components()
        config = load_config(args.config, registry)
    if args.group not in config.groups:
        raise EicaError(f"{args.config}: no group {args.group!r} (groups: {config.groups})")
    if not config.transport.cls.crosses_processes:
        log.warning("an in-process transport in a node of its own talks to no one")
    config = with_endpoints(config, args.listen, args.connect)
    return runner.run(_run_group, config, registry, args)


def with_endpoints(config: SwarmConfig, listen: list[str] | None,
                   connect: list[str] | None) -> SwarmConfig:
    """One swarm config for every machine: each node names its own endpoints (the
    transport says how they enter its settings)."""
    if listen is None and connect is None:
        return config
    spec = config.transport
    kind = spec.resolved_kind
    settings = spec.cls.with_endpoints(spec.chosen, listen, connect)
    return config.replace(transport=TransportSpec(kind=kind,
                                                  settings={**spec.settings, kind: settings}))


async def _run_group(config: SwarmConfig, registry: ComponentRegistry,
                     args: argparse.Namespace) -> int:
    from .._core.clock import FollowedClock, RealClock
    from .._core.swarm import TraceWriter, make_node, open_trace
    from ..record._follow import ClockFollower

    clock = FollowedClock() if args.follow_clock else RealClock(args.clock_origin)
    node = make_node(config, virtual=False, group=args.group, registry=registry, clock=clock)
    out = open_trace(args.trace)
    trace: TraceWriter | None = None
    try:
        async with anyio.create_task_group() as tg:
            await tg.start(runner.cancel_on_signals, tg.cancel_scope)
            # Subscriptions (trace, clock) need an open session: start it before the node.
            # structlog loads meanwhile (the loop only waits for the session), not at the
            # first warning on the loop (decision 0165).
            threading.Thread(target=logs.warm, name="eica-logs", daemon=True).start()
            await node.transport.start()
            trace = TraceWriter(node, out) if out is not None else None
            tg.start_soon(_warn_if_alone, node.transport, args.group)
            if isinstance(clock, FollowedClock):
                follower = ClockFollower(clock, node.bus)
                log.info("waiting for the replay clock", group=args.group)
                await follower.started.wait()
            # What start-up made (modules, config, the registry) lives as long as the node:
            # out of the collector's sight, a full collection has far less to walk.
            gc.freeze()
            await node.run(args.duration)
            tg.cancel_scope.cancel()
    finally:
        if trace is not None:
            trace.close()
        if out is not None:
            out.close()
        with anyio.CancelScope(shield=True), anyio.move_on_after(1.0):
            await node.transport.aclose()
        if args.stats:
            _write_stats(args.stats, node.name, node.transport)
    return int(args.end_code) if _print_result(node) else 0


async def _warn_if_alone(transport: Transport, group: str) -> None:
    """One warning when a node, once its transport had time to look, has found no one:
    its messages reach no one (a router not started, a wrong endpoint)."""
    warning = await transport.check_reach()
    if warning is not None:
        log.warning(warning, group=group)


def _write_stats(path: str, name: str, transport: object) -> None:
    stats: dict[str, object] = {"node": name}
    for what in ("counters", "accounting"):
        fn = getattr(transport, what, None)
        if callable(fn):
            stats[what] = fn()
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(stats, fh)


def cmd_launch(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .launch import RUN_ENDED_EXIT, Child, launch, router_argv

    registry = _components()
    config = load_config(args.config, registry)
    cls = _crossing(config, "launching groups as processes")
    settings = config.transport.chosen
    services = []
    router_at: list[str] = []
    if args.router is not None:
        words, router_at = cls.router_command(settings, args.config,
                                              [args.router] if args.router else [])
        services.append(Child("router", router_argv(
            words, options=("--die-with-parent", str(os.getpid())))))
    for d in (args.trace_dir, args.stats_dir):
        if d:
            Path(d).mkdir(parents=True, exist_ok=True)

    origin = time.time() + args.start_in

    def node_args(group: str) -> list[str]:
        out = ["--die-with-parent", str(os.getpid()), "--end-code", str(RUN_ENDED_EXIT)]
        out += ["--follow-clock"] if args.follow_clock else ["--clock-origin", repr(origin)]
        if args.trace_dir:
            out += ["--trace", str(Path(args.trace_dir) / f"{group}.jsonl")]
        if args.stats_dir:
            out += ["--stats", str(Path(args.stats_dir) / f"{group}.json")]
        return out

    where = (f"a router started here on {', '.join(router_at)}" if router_at
             else cls.reach(settings))
    print(f"eica: launch: {len(config.groups)} groups ({', '.join(config.groups)}) over "
          f"{config.transport.resolved_kind}, through {where}", file=sys.stderr, flush=True)

    async def main() -> None:
        async with anyio.create_task_group() as tg:
            await tg.start(runner.cancel_on_signals, tg.cancel_scope)
            await launch(config, args.config, extra_argv=["--log-level", args.log_level],
                         node_args=node_args, services=services, duration=args.duration,
                         registry=registry)
            tg.cancel_scope.cancel()

    runner.run(main)
    return 0


def cmd_status(args: argparse.Namespace) -> int:
    from .._core.codec import Codec
    from .._core.messages import MessageRegistry
    from .._core.swarm import make_transport
    from .status import census, render

    config = load_config(args.config, _components())
    transport = make_transport(config, Codec(MessageRegistry.with_plugins()))

    async def main() -> list[dict[str, object]]:
        try:
            found = await census(transport, config.swarm.robot, args.wait)
        finally:
            await transport.aclose()
        return found.rows()

    rows = runner.run(main)
    if args.json:
        print(json.dumps(rows))
    else:
        render(rows)
    if not rows:  # an empty table says nothing about why
        reach = config.transport.cls.reach(config.transport.chosen)
        print(f"eica: status: no actor of robot {config.swarm.robot!r} answered within "
              f"{args.wait:g} s (through {reach}): is the swarm running (eica launch) and "
              "its router reachable?", file=sys.stderr)
        return 1
    return 0


FOXGLOVE_JSON_DEFAULT = ("state", "percept", "trace", "command", "reflex")


def cmd_params(args: argparse.Namespace) -> int:
    from .paramref import reference

    registry = _components()
    unknown = [k for k in args.kinds if registry.get(k) is None]
    if unknown:
        raise EicaError(f"no component kind {unknown[0]!r}; known: {', '.join(registry.names())}")
    sys.stdout.write(reference(registry, args.kinds or None))
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    from ..record._recording import end_summary
    from ..record._sessions import record, record_remote

    if os.path.isdir(args.out):
        raise EicaError(f"--out {args.out}: is a directory; give the path of a file")
    if os.path.exists(args.out) and not args.overwrite:
        raise EicaError(f"{args.out} exists: give another --out, or --overwrite to replace it")
    registry = _components()
    config = load_config(args.config, registry)
    json_topics: list[str] = []
    if args.foxglove_json is not None:
        json_topics = args.foxglove_json or [f"eica/{config.swarm.robot}/{c}/**"
                                             for c in FOXGLOVE_JSON_DEFAULT]
    if args.remote:
        if args.virtual:
            raise EicaError("--remote records a live swarm: it cannot be --virtual")
        _crossing(config, "a remote recorder")
    elif (args.virtual or config.clock.mode == "virtual") and args.duration is None:
        raise EicaError("a virtual-time recording needs --duration")
    else:
        config = in_one_process_if_virtual(config, args.virtual, None)

    async def main() -> None:
        async with anyio.create_task_group() as tg:
            await tg.start(runner.cancel_on_signals, tg.cancel_scope)
            if args.remote:
                await record_remote(config, args.out, args.duration, json_topics=json_topics)
            else:
                await record(config, registry, args.out, args.duration,
                             True if args.virtual else None, json_topics=json_topics)
            tg.cancel_scope.cancel()

    _check_writable(args.out)
    with contextlib.suppress(FileNotFoundError):
        os.remove(args.out)  # --overwrite: a file left now is this run's
    try:
        runner.run(main)
    except BaseException as exc:
        if os.path.exists(args.out) and not isinstance(exc, KeyboardInterrupt):
            # Kept for a post-mortem, out of the way: the same command can be run again.
            kept = _failed_name(args.out)
            os.replace(args.out, kept)
            print(f"eica: {kept} keeps what was recorded before the error (its end metadata "
                  f"says outcome = failed); {args.out} is free for the rerun", file=sys.stderr)
        raise
    if not os.path.exists(args.out):  # stopped before the recorder had started
        print("eica: stopped before anything was recorded", file=sys.stderr)
        return 1
    # the file's own account: a run stopped by a signal returns no count
    count, end = end_summary(args.out)
    print(json.dumps({"out": args.out, "messages": count, "outcome": end.get("outcome")}))
    return 0


def _check_writable(out: str) -> None:
    """A file can be made at ``out`` (its folders created), or one line says why not,
    before anything runs."""
    if os.path.isdir(out):
        raise EicaError(f"--out {out}: is a directory; give the path of a file")
    folder = os.path.dirname(os.path.abspath(out))
    while not os.path.exists(folder):  # the nearest folder that exists must be one
        folder = os.path.dirname(folder)
    if not os.path.isdir(folder):
        raise EicaError(f"--out {out}: cannot write it: {folder} is a file, not a folder")
    try:
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        if not os.path.exists(out):  # an existing one is replaced only once the run starts
            with open(out, "xb"):
                pass
            os.remove(out)
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename and exc.filename != out else ""
        raise EicaError(f"--out {out}: cannot write it: {exc.strerror}{where}") from None


def _failed_name(out: str) -> str:
    """``run.mcap`` -> ``run.failed.mcap`` (``run.failed-2.mcap``... if that is taken)."""
    stem, ext = os.path.splitext(out)
    name, n = f"{stem}.failed{ext}", 1
    while os.path.exists(name):
        n += 1
        name = f"{stem}.failed-{n}{ext}"
    return name


def cmd_replay(args: argparse.Namespace) -> int:
    from ..record._sessions import Replayed, diff_report, equivalent, identical, replay

    registry = _components()
    config = load_config(args.config, registry)
    virtual = args.speed is None
    if args.group is not None and virtual:
        raise EicaError("--group replays across processes: it needs --speed")
    done: list[Replayed] = []

    async def main() -> None:
        async with anyio.create_task_group() as tg:
            await tg.start(runner.cancel_on_signals, tg.cancel_scope)
            done.append(await replay(args.recording, config, registry, virtual=virtual,
                                     speed=args.speed or 1.0, categories=tuple(args.inputs),
                                     group=args.group))
            tg.cancel_scope.cancel()

    runner.run(main)
    if not done:
        print("eica: the replay was stopped before the recording's end: nothing compared",
              file=sys.stderr)
        return 1
    result = done[0]
    same = identical(result)
    # As diff(1) does: 1 when the outputs differ (beyond --tolerance, if given), so a CI
    # job that replays a golden recording fails on a changed behaviour.
    agree = same if args.tolerance is None else equivalent(result, args.tolerance)
    if args.diff:
        print(diff_report(result))
    else:
        summary = {"inputs": result.inputs, "outputs": len(result.outputs), "identical": same}
        if args.tolerance is not None:
            summary["within_tolerance"] = agree
        print(json.dumps(summary))
    if not agree:
        beyond = "" if args.tolerance is None else f" beyond --tolerance {args.tolerance:g}"
        print(f"eica: the replayed outputs differ from the recorded ones{beyond}",
              file=sys.stderr)
        return 1
    return 0


def cmd_bench_core(args: argparse.Namespace) -> int:
    from .bench import bench_core

    figures = bench_core(timer_seconds=args.seconds)
    print(json.dumps(figures, indent=None if args.json else 2))
    return 0


def cmd_graph(args: argparse.Namespace) -> int:
    from .._core.graph import GraphvizMissing, config_graph, render

    graph = config_graph(args.config)
    try:
        out = render(graph, args.format)
    except GraphvizMissing as exc:
        print(f"eica: {exc}", file=sys.stderr)
        return 2
    data = out.encode() if isinstance(out, str) else out
    if args.out is not None:
        Path(args.out).write_bytes(data)
    elif isinstance(out, str):
        sys.stdout.write(out)
    else:
        sys.stdout.flush()
        sys.stdout.buffer.write(data)
    return 0


def cmd_bench_plugin(args: argparse.Namespace) -> int:
    """A benchmark an application registered under ``eica.benches``: a function -> dict."""
    figures = args.bench.load()()
    print(json.dumps(figures, indent=None if args.json else 2, default=float))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(plugins=_plugins_for(_command_of(words)))
    args = parser.parse_args(words)
    configure_logging(args.log_level, args.log_json)
    try:
        code: int = args.func(args)
    except EicaError as exc:
        return _report([exc])
    except BaseExceptionGroup as group:  # an actor's error, through the task groups
        errors = _leaves(group)
        if not all(isinstance(e, EicaError) for e in errors):
            raise
        return _report(errors)
    except KeyboardInterrupt:
        return 0
    return code


def _leaves(exc: BaseException) -> list[BaseException]:
    if isinstance(exc, BaseExceptionGroup):
        return [leaf for sub in exc.exceptions for leaf in _leaves(sub)]
    return [exc]


def _report(errors: Sequence[BaseException]) -> int:
    """Our errors as one line each, not a traceback: 1 for an escalation, else 2."""
    for text in dict.fromkeys(
            f"escalation: {e}" if isinstance(e, EscalationError) else str(e) for e in errors):
        print(f"eica: {text}", file=sys.stderr)
    return 1 if any(isinstance(e, EscalationError) for e in errors) else 2


if __name__ == "__main__":
    sys.exit(main())
