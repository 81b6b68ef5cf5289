"""A component created at run time in another group comes back when ``eica launch``
restarts that group's process, over real zenoh on loopback.

Two groups: ``control`` holds a gaze Setup that creates ``glance`` (an example motor
plan) in ``plans``, which has no configured actors of its own. SIGKILL the ``plans``
process: ``eica launch`` restarts it bare, and the control node re-announces ``glance``
when the new node's presence appears. SIGKILL ``control``: its Setup creates again at
start, and the ``plans`` node treats the repeat as a no-op. ``eica status`` shows the
per-node counters that tell both stories.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest
from deploy_helpers import PATIENCE_S, Procs, eica, group_pids, router_cmd, wait_until
from zenoh_helpers import child_env, free_port

pytestmark = pytest.mark.zenoh

ROBOT = "rc"
CONFIG = """
[swarm]
robot = "{robot}"
name = "recreate"
groups = ["plans"]          # only runtime-created components live there

[transport]
kind = "zenoh"

[transport.zenoh]
mode = "peer"
connect = ["{endpoint}"]
listen = ["tcp/127.0.0.1:0"]
multicast_scouting = false
lease_ms = 1000
keep_alive = 4

[transport.zenoh.extra]
"connect/retry" = {{ period_init_ms = 100, period_max_ms = 500, period_increase_factor = 1.5 }}

[scheduling]
status_period_s = 0.25

[integrator]        # glance acts on the head: the graph check at load wants its integrator
group = "control"
[integrator.channels.head]
mode = "select"

[[actors]]
kind = "gaze.setup"
name = "setup"
group = "control"

[[actors.params.components]]
kind = "example.fixate"
name = "glance"
group = "plans"
rate_hz = 5.0
[actors.params.components.params]
yaw_rad = 0.1
pitch_rad = 0.0
"""


class Presence:
    def __init__(self, procs: Procs, endpoint: str) -> None:
        settings = {"listen": [], "connect": [endpoint]}
        self.child = procs.observer(["--settings", json.dumps(settings), "--watch",
                                     f"eica/{ROBOT}/alive/*"])
        self.child.expect(lambda e: e["event"] == "ready", PATIENCE_S)
        self.events: list[dict[str, Any]] = []

    def poll(self) -> list[dict[str, Any]]:
        while not self.child.events.empty():
            self.events.append(self.child.events.get_nowait())
        return self.events

    def changes(self, name: str, since: int = 0) -> list[bool]:
        return [e["alive"] for e in self.poll()[since:]
                if e["event"] == "presence" and e["name"].rsplit("/", 1)[-1] == name]


def status(config: Path) -> dict[str, dict[str, Any]]:
    out = subprocess.run(eica("status", str(config), "--json", "--wait", "3"),
                         capture_output=True, text=True, timeout=PATIENCE_S, env=child_env(),
                         check=True)
    return {r["actor"]: r for r in json.loads(out.stdout)}


def restart(launch_pid: int, group: str, presence: Presence) -> int:
    """SIGKILL the group's process; wait until it is gone from liveliness and relaunched."""
    old = group_pids(launch_pid)
    mark = len(presence.poll())
    subprocess.run(["kill", "-KILL", str(old[group])], check=True)
    reporter = f"{group}.status"
    wait_until(lambda: False in presence.changes(reporter, mark), PATIENCE_S,
               f"{group}'s presence to vanish")
    wait_until(lambda: group_pids(launch_pid).get(group) not in (None, old[group]), PATIENCE_S,
               f"eica launch to restart {group}")
    wait_until(lambda: presence.changes(reporter, mark)[-1:] == [True], 2 * PATIENCE_S,
               f"the restarted {group} node")
    return mark


def test_a_runtime_created_component_survives_its_group_restarting(
        procs: Procs, tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    config = tmp_path / "recreate.toml"
    config.write_text(CONFIG.format(robot=ROBOT, endpoint=endpoint), encoding="utf-8")
    router = procs.start(router_cmd("--listen", endpoint), tmp_path / "router.log")
    router.wait_for_line("router ready", PATIENCE_S)
    presence = Presence(procs, endpoint)
    launch = procs.start(eica("--log-level", "info", "launch", str(config)),
                         tmp_path / "launch.log")
    # However the two processes came up (Setup may create before `plans` is listening),
    # the component runs in `plans`.
    wait_until(lambda: presence.changes("glance")[-1:] == [True], 2 * PATIENCE_S, "glance to run")
    assert status(config)["glance"]["node"] == "plans"

    # The plans process dies: it comes back bare, and gets glance back.
    mark = restart(launch.pid, "plans", presence)
    wait_until(lambda: presence.changes("glance", mark)[-1:] == [True], PATIENCE_S,
               "glance to run again in the restarted plans node")
    assert presence.changes("glance", mark)[0] is False
    rows = status(config)
    assert rows["glance"]["node"] == "plans" and rows["glance"]["ticks"] > 0
    assert rows["control.status"]["transport"]["reannounced"] >= 1
    assert rows["plans.status"]["transport"]["rejected_control"] == 0

    # The control process dies: its Setup creates again at start; plans keeps its glance.
    mark = restart(launch.pid, "control", presence)
    wait_until(lambda: status(config).get("plans.status", {}).get("transport", {})
               .get("repeated_creates", 0) >= 1, PATIENCE_S, "plans to see the repeated create")
    assert presence.changes("glance", mark) == []  # never went away
    rows = status(config)
    assert rows["plans.status"]["transport"]["rejected_control"] == 0
    assert rows["glance"]["restarts"] == 0

    assert launch.stop()[0] == 0
    assert router.stop()[0] == 0
