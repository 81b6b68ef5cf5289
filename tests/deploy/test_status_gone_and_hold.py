"""``eica status`` after a group's process is killed outright: its actors show as gone, with
the time they went (the survivors remember: the dead say nothing), and the executer shows
that it holds the robot because its commander (the integrator, in that group) vanished."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from deploy_helpers import (
    PATIENCE_S,
    Procs,
    child_env,
    distributed_config,
    eica,
    live_actors,
    router_cmd,
    wait_until,
)

pytestmark = pytest.mark.zenoh

PLANS = {"integrator", "sweep", "fixate"}  # the plans group (the executer's commander)


def _status(config: Path) -> list[dict[str, Any]]:
    out = subprocess.run(eica("status", str(config), "--json", "--wait", "2"),
                         capture_output=True, text=True, timeout=PATIENCE_S, env=child_env(),
                         check=False)
    assert out.returncode in (0, 1), out.stderr
    rows: list[dict[str, Any]] = json.loads(out.stdout)
    return rows


def test_a_killed_groups_actors_show_as_gone_and_the_executer_holds(procs: Procs,
                                                                     tmp_path: Path) -> None:
    config, endpoint = distributed_config(tmp_path)
    router = procs.start(router_cmd("--listen", endpoint), tmp_path / "router.log")
    router.wait_for_line("router ready", PATIENCE_S)
    nodes = {g: procs.start(eica("node", str(config), "--group", g), tmp_path / f"{g}.log")
             for g in ("motion", "plans", "control")}
    rows = live_actors(config, {"executer", "steer", *PLANS})
    executer = next(r for r in rows if r["actor"] == "executer")
    assert executer.get("hold", "absent") is None  # it follows commands: no hold
    killed_at = time.time()
    nodes["plans"].proc.send_signal(signal.SIGKILL)
    nodes["plans"].proc.wait(PATIENCE_S)

    def gone_and_holding() -> list[dict[str, Any]] | None:
        rows = _status(config)
        by = {r["actor"]: r for r in rows}
        ok = (all(a in by and not by[a]["alive"] and by[a].get("gone_since") for a in PLANS)
              and by.get("executer", {}).get("hold") == "hold_commander_lost")
        return rows if ok else None

    rows = wait_until(gone_and_holding, 2 * PATIENCE_S,
                      "the plans' actors gone and the executer holding")
    by = {r["actor"]: r for r in rows}
    for a in PLANS:
        assert killed_at - 1.0 <= by[a]["gone_since"] <= time.time()
    assert by["executer"]["alive"] and by["executer"]["hold_since"] >= killed_at - 1.0
    assert by["steer"]["alive"] and "gone_since" not in by["steer"]

    table = subprocess.run(eica("status", str(config), "--wait", "2"), capture_output=True,
                           text=True, timeout=PATIENCE_S, env=child_env(), check=False)
    text = " ".join(table.stdout.split())
    assert "gone since " in text and "fixate, integrator, plans.status, sweep" in text, \
        table.stdout
    assert "executer executer: HOLDING the robot since" in text
    assert "its commander vanished" in text
