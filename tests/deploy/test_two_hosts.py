"""Two hosts for real: node groups in two network namespaces joined by a veth pair.

Host A runs the router, the motion group (executer, reflex) and an observer;
host B runs the plans (with the integrator) and control groups. Taking the link
down must make the executer's side notice the integrator gone within the
configured lease and hold still until the link is back; bringing it back must
resume the swarm with no process restarted, and every command the integrator
published is either delivered or counted as missing (sequence gaps) by the
executer's node.
"""

from __future__ import annotations

import itertools
import json
import signal
import statistics
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from deploy_helpers import PATIENCE_S, Procs, distributed_config, eica, router_cmd, wait_until
from zenoh_helpers import Child, Hosts, hosts_or_skip

pytestmark = pytest.mark.zenoh

LEASE_S = 1.0      # transport.zenoh.lease_ms in configs/example-distributed.toml
MARGIN_S = 4.0     # keep-alive period (lease / 4) and a loaded 2-core machine's stalls; the
                   # sum stays well under zenoh's default 10 s lease, so the 1 s one is at work
OUTAGE_S = 2.5
RESUMED_S = 1.0    # the example executer's watchdog is 0.5 s
MOVES = 50         # head moves within RESUMED_S: the 100 Hz sweep moves it every command
COMMAND_KEY = "eica/demo/command/head"


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    yield from hosts_or_skip(232)


def _events(child: Child, into: list[dict[str, Any]]) -> list[dict[str, Any]]:
    while not child.events.empty():
        into.append(child.events.get_nowait())
    return into


def _integrator(events: list[dict[str, Any]], alive: bool, after: float) -> Any:
    return next((e for e in events if e["event"] == "presence" and e["t"] >= after
                 and e["name"].endswith("/integrator") and e["alive"] is alive), None)


def _states(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return sorted((e for e in events if e["event"] == "msg"), key=lambda e: e["stamp"])


def _published_at(states: list[dict[str, Any]], before: float) -> Callable[[dict[str, Any]], float]:
    """When a state was published, on this process's clock, from its stamp (node time).

    The observer's arrival time is no measure during the outage: the executer's states
    kept coming at its rate but reached the observer (on the same host) only once the
    link was back. Node time is the monotonic clock plus a constant, so the constant is
    the least delay seen before the cut (less the smallest delivery latency, ~ms).
    """
    offset = min(e["t"] - e["stamp"] for e in states if e["t"] < before)
    return lambda e: float(e["stamp"]) + offset


def _stepped_through(states: list[dict[str, Any]], hold: dict[str, Any], back_at: float,
                     at: Callable[[dict[str, Any]], float], down_at: float) -> float:
    """States the executer published from ``hold`` to the first state after ``back_at``,
    over what its own rate before the cut gives for that time: ~1 if it kept stepping
    through the outage, far less if it froze. Published = those the observer got plus those
    lost on the way (zenoh may drop part of what queued up behind the cut link; the
    observer counts each as a gap when the next state arrives)."""
    before = [e for e in states if at(e) < down_at]
    period = statistics.median(b["stamp"] - a["stamp"] for a, b in itertools.pairwise(before))
    i = states.index(hold)
    j = next(k for k, e in enumerate(states) if at(e) >= back_at)
    got = j - i
    lost = states[j]["stats"]["dropped"] - hold["stats"]["dropped"]
    return float((got + lost) / ((states[j]["stamp"] - hold["stamp"]) / period))


def _commanded(states: list[dict[str, Any]], when: Callable[[dict[str, Any]], float],
               after: float) -> bool:
    """The newest states, all published after ``after``, show the executer commanded again:
    no hold for RESUMED_S (longer than its watchdog) and the head moving all along.

    Commands queued during the outage can arrive in one burst when the link is back: that
    lifts the hold for one watchdog period and moves the head once; only fresh commands
    keep it moving for longer.
    """
    run: list[dict[str, Any]] = []
    for e in reversed(states):
        if when(e) <= after or e["values"]["holding"]:
            break
        run.append(e)
    return (bool(run) and run[0]["stamp"] - run[-1]["stamp"] >= RESUMED_S
            and run[0]["values"]["applied"] - run[-1]["values"]["applied"] >= MOVES)


def test_link_loss_holds_the_executer_and_the_swarm_resumes_without_restart(
        hosts: Hosts, procs: Procs, tmp_path: Path) -> None:
    router_ep = f"tcp/{hosts.addr_a}:7447"
    config, _ = distributed_config(tmp_path, router_ep)
    in_a, in_b = hosts.prefix(hosts.ns_a), hosts.prefix(hosts.ns_b)
    router = procs.start(router_cmd("--listen", router_ep, "--config", str(config)),
                         tmp_path / "router.log", in_a)
    router.wait_for_line("router ready", PATIENCE_S)

    def node(group: str, addr: str, prefix: list[str]) -> Any:
        return procs.start(eica("node", str(config), "--group", group,
                                "--listen", f"tcp/{addr}:0", "--connect", router_ep,
                                "--stats", str(tmp_path / f"{group}.json"),
                                "--trace", str(tmp_path / f"{group}.jsonl")),
                           tmp_path / f"{group}.log", prefix)

    motion = node("motion", hosts.addr_a, in_a)
    observer = procs.observer(["--settings", json.dumps({"listen": [], "connect": [router_ep]}),
                               "--watch", "eica/demo/alive/*",
                               "--subscribe", "eica/demo/state/executer"], in_a)
    plans = node("plans", hosts.addr_b, in_b)
    control = node("control", hosts.addr_b, in_b)
    events: list[dict[str, Any]] = []

    def commanded(when: Callable[[dict[str, Any]], float], after: float) -> bool:
        return _commanded(_states(_events(observer, events)), when, after)

    wait_until(lambda: _integrator(_events(observer, events), True, 0.0), 2 * PATIENCE_S,
               "the integrator")
    wait_until(lambda: commanded(lambda e: e["t"], 0.0), PATIENCE_S,
               "the executer to be commanded")
    at = _published_at(_states(events), time.monotonic())

    hosts.link(up=False)
    down_at = time.monotonic()
    lost = wait_until(lambda: _integrator(_events(observer, events), False, down_at),
                      LEASE_S + MARGIN_S + 2.0, "the integrator to vanish")
    assert lost["t"] - down_at <= LEASE_S + MARGIN_S
    time.sleep(max(0.0, down_at + OUTAGE_S - time.monotonic()))
    back_at = time.monotonic()   # nothing can have crossed the link before this
    hosts.link(up=True)
    # from back_at, not from when link() returns: zenoh may reconnect, and the integrator's
    # presence come back, before the namespace commands that raise the link have returned
    # 20 s: usually 0.1-0.7 s; over 10 s when a lost link's close (10 s linger) held the
    # receive workers that reconnecting needs (decision 0145)
    wait_until(lambda: _integrator(_events(observer, events), True, back_at), PATIENCE_S,
               "the integrator to come back")
    # usually ~4.4 s after the link is back: the robot's node gets the commander's "gone"
    # only then, holds, and takes it back after a steady flow of commands plus RESUMED_S
    wait_until(lambda: commanded(at, back_at), PATIENCE_S, "the executer to resume")
    states = _states(events)
    # Which command was the last through before the cut is a race; what matters is that
    # from its first hold (within the lease) until the link is back the executer stays
    # held, at one position. It holds by its command watchdog (0.5 s): its own view of
    # the commander's liveliness has seen the loss only once the link was back (its node
    # listens on the link; the observer, which does not, sees it within the lease).
    hold = next(e for e in states if at(e) >= down_at and e["values"]["holding"])
    assert at(hold) - down_at <= LEASE_S + MARGIN_S + 0.1
    outage = [e for e in states if at(hold) <= at(e) < back_at]
    assert _stepped_through(states, hold, back_at, at, down_at) >= 0.7
    assert all(e["values"]["holding"] for e in outage)   # no resume while unreachable
    assert len({(e["values"]["yaw"], e["values"]["pitch"], e["values"]["applied"])
                for e in outage}) == 1   # nothing moved while the commander was unreachable
    assert all(p.proc.poll() is None for p in (router, motion, plans, control))  # no restart

    # Stop host B first so everything its integrator sent has had its chance to arrive.
    for p in (control, plans, motion):
        assert p.stop(signal.SIGTERM)[0] == 0
    sent = json.loads((tmp_path / "plans.json").read_text())["accounting"]["published"]
    pub = sent[COMMAND_KEY]
    got = json.loads((tmp_path / "motion.json").read_text())["accounting"]["subscriptions"]
    subs = got["eica/demo/command/*"]
    assert subs
    for sub in subs:  # the executer's stream and the trace writer
        assert set(sub["senders"]) == {pub["sender"]}   # only the integrator's commands
        first, last, count = sub["senders"][pub["sender"]]
        gaps = last - first + 1 - count
        assert sub["gaps"] == gaps                  # every missing command is counted
        # (whether any go missing depends on zenoh: in most runs ~1 s of 100 Hz commands were
        # unroutable and counted; in one CI run the link came back before zenoh gave them up,
        # and all were delivered late: either way none is lost silently)
        assert pub["seq"] - last <= 2               # and none went missing silently at the end
        assert sub["overflow"] == 0
    assert router.stop()[0] == 0
