"""``eica status``: the live actors across the network and their health figures.

Presence comes from liveliness (one token per actor); the figures from the
``status/<actor>`` messages each node publishes once per status period. Each
node (in real time) also publishes its transport counters (``NodeStatus`` on
``status/<node>.node``): they are shown as a second table, one row per node, and in
``--json`` under ``transport`` in the row of that node's status reporter
(``<node>.status``), so the actor rows keep their shape.

A group killed outright says nothing, so its survivors remember: each node publishes the
actors it saw vanish (``Departures``), shown as gone with the time they went; an executer
publishes whether it holds the robot and why (``ExecuterHold``), shown under the table
and in ``--json`` as ``hold``/``hold_since`` in its row.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import anyio

from .._core.bus import Bus
from .._core.creations import reporter_name
from .._core.messages import ActorStatus, Departures, ExecuterHold, Message, NodeStatus
from .._core.topics import Category
from .._core.transport import Transport

NODE_COLUMNS = ("node", "group", "transport", "actors", "published", "delivered", "rejected",
                "gaps", "handoff_overflow", "rejected_control", "repeated_creates",
                "reannounced")
#: short headers: the node table must fit beside a terminal's width
NODE_HEADERS = {"transport": "via", "handoff_overflow": "overflow",
                "rejected_control": "refused ctl", "repeated_creates": "repeats",
                "reannounced": "re-sent"}
ACTOR_COLUMNS = ("actor", "alive", "kind", "node", "attentionality", "intentionality",
                 "rate_hz", "ticks", "overruns", "restarts", "drops", "rejected")
#: short headers: the actor table must fit an 80-column terminal without cutting names
ACTOR_HEADERS = {"alive": "up", "attentionality": "attn", "intentionality": "intent",
                 "rate_hz": "Hz", "overruns": "over", "restarts": "rst", "rejected": "rej"}
NAME_MIN_WIDTH = {"actor": 8, "kind": 5, "node": 5}
#: why an executer holds the robot, in words (ExecuterHold.why)
HOLD_WHY = {"hold_commander_lost": "its commander vanished (the integrator's node is gone)",
            "hold_watchdog": "no fresh command within its watchdog",
            "estop_hold": "an e-stop is latched (servos held)",
            "estop_torque_off": "an e-stop is latched (torque off)"}


@dataclasses.dataclass(slots=True)
class Census:
    alive: set[str] = dataclasses.field(default_factory=set)
    status: dict[str, ActorStatus] = dataclasses.field(default_factory=dict)
    nodes: dict[str, NodeStatus] = dataclasses.field(default_factory=dict)
    #: actor -> when it vanished (wall clock), the earliest any survivor saw
    gone: dict[str, float] = dataclasses.field(default_factory=dict)
    holds: dict[str, ExecuterHold] = dataclasses.field(default_factory=dict)

    def departed(self, msg: Departures) -> None:
        for name, t in msg.gone.items():
            self.gone[name] = min(t, self.gone.get(name, t))

    def rows(self) -> list[dict[str, Any]]:
        """One row per actor (those seen vanishing too, as gone); a node's counters ride in
        its status reporter's row, an executer's hold in its own."""
        transports = {reporter_name(n.node): node_row(n) for n in self.nodes.values()}
        gone = {n: t for n, t in self.gone.items() if n not in self.alive}
        out = []
        for name in sorted(self.alive | set(self.status) | set(gone)):
            s = self.status.get(name)
            row: dict[str, Any] = {"actor": name, "alive": name in self.alive}
            if name in gone:
                row["gone_since"] = gone[name]
            if s is not None:
                row.update(kind=s.kind, node=s.node, attentionality=s.attentionality,
                           intentionality=s.intentionality, rate_hz=round(s.rate_hz, 2),
                           ticks=s.ticks, overruns=s.overruns, restarts=s.restarts,
                           drops=s.drops, rejected=s.rejected)
            if name in transports:
                row["transport"] = transports[name]
            hold = self.holds.get(name)
            if hold is not None and name in self.alive:
                row["hold"] = hold.why or None
                row["hold_since"] = hold.since if hold.why else None
            out.append(row)
        return out


def node_row(n: NodeStatus) -> dict[str, Any]:
    row: dict[str, Any] = {c: getattr(n, c) for c in NODE_COLUMNS}
    row["counters"] = dict(n.counters)
    return row


async def census(transport: Transport, robot: str, wait_s: float) -> Census:
    bus = Bus(transport, robot)
    found = Census()
    prefix = bus.key(Category.ALIVE, "")

    def presence(name: str, alive: bool) -> None:
        actor = name[len(prefix):]
        (found.alive.add if alive else found.alive.discard)(actor)

    def status(_key: str, msg: Message) -> None:
        if isinstance(msg, ActorStatus):
            found.status[msg.name] = msg
        elif isinstance(msg, NodeStatus):
            found.nodes[msg.node] = msg
        elif isinstance(msg, Departures):
            found.departed(msg)
        elif isinstance(msg, ExecuterHold):
            found.holds[msg.name] = msg

    await transport.start()
    watch = transport.watch_presence(bus.key(Category.ALIVE, "*"), presence)
    sub = transport.subscribe(bus.key(Category.STATUS, "*"), status)
    try:
        await anyio.sleep(wait_s)
    finally:
        watch.close()
        sub.close()
    return found


def render(rows: list[dict[str, Any]]) -> None:
    """The actors' table, then the nodes' transport counters (from the reporters' rows)."""
    from rich import box
    from rich.console import Console
    from rich.table import Table

    console = Console()
    if not console.is_terminal:  # a pipe or a file: whole names, however wide the rows
        console = Console(width=max(console.width, 400))
    # light borders, folded names: at 80 columns a name cut to "act…" named nothing
    table = Table(title="eica status", box=box.SIMPLE_HEAD, collapse_padding=True,
                  pad_edge=False)
    for c in ACTOR_COLUMNS:
        table.add_column(ACTOR_HEADERS.get(c, c), overflow="fold",
                         min_width=NAME_MIN_WIDTH.get(c))
    now = time.time()
    for r in rows:
        table.add_row(*(_cell(r.get(c, "")) for c in ACTOR_COLUMNS))
    console.print(table)
    for line in [*gone_lines(rows, now), *hold_lines(rows, now)]:
        console.print(line, highlight=False)
    nodes = [r["transport"] for r in rows if "transport" in r]
    if not nodes:
        return
    per_node = Table(title="transport per node")
    for c in NODE_COLUMNS:
        per_node.add_column(NODE_HEADERS.get(c, c), overflow="fold")
    for n in nodes:
        per_node.add_row(*(str(n.get(c, "")) for c in NODE_COLUMNS))
    console.print(per_node)


def gone_lines(rows: list[dict[str, Any]], now: float) -> list[str]:
    """The actors seen vanishing, grouped by the second they went (a killed group's at
    once): the table's "gone" rows with their time."""
    by_time: dict[str, list[str]] = {}
    for r in rows:
        if r.get("gone_since") is not None and not r["alive"]:
            when = f"{time.strftime('%H:%M:%S', time.localtime(r['gone_since']))} " \
                   f"({_age(now - r['gone_since'])} ago)"
            by_time.setdefault(when, []).append(r["actor"])
    return [f"gone since {when}: {', '.join(names)}" for when, names in by_time.items()]


def hold_lines(rows: list[dict[str, Any]], now: float) -> list[str]:
    """One line per executer: whether it holds the robot, since when and why."""
    out = []
    for r in rows:
        if "hold" not in r:
            continue
        if r["hold"] is None:
            out.append(f"executer {r['actor']}: follows commands")
            continue
        since = time.strftime("%H:%M:%S", time.localtime(r["hold_since"]))
        why = HOLD_WHY.get(r["hold"], r["hold"])
        out.append(f"executer {r['actor']}: HOLDING the robot since {since} "
                   f"({_age(now - r['hold_since'])}): {why}")
    return out


def _age(seconds: float) -> str:
    s = max(0, round(seconds))
    return f"{s}s" if s < 120 else f"{s // 60}m" if s < 7200 else f"{s // 3600}h"


def _cell(value: Any) -> str:
    """Floats to 2 decimals at most (steering values, rates): the width is for the names."""
    if isinstance(value, bool):
        return "up" if value else "gone"
    if isinstance(value, float):
        return f"{value:.2f}".rstrip("0").rstrip(".")
    return str(value)
