"""The component author's path end to end: ``examples/author`` (a package of its own, with
entry points for its components and messages) is pip-installed into a folder of its own
(the test venv is left as it is) and run in one process and in two; its monitor ends the
run with a result, which eica prints."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from zenoh_helpers import ROOT, free_port

EXAMPLE = ROOT / "examples" / "author"


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    target = tmp_path_factory.mktemp("author-site")
    # Without a build environment when the backend is here (the test extra has it): fast,
    # and no index needed.
    isolation = [] if importlib.util.find_spec("hatchling") is None else ["--no-build-isolation"]
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", *isolation,
                    "--target", str(target), str(EXAMPLE)], check=True, timeout=150)
    return target


def eica(site: Path, cwd: Path, *args: str, timeout: float) -> dict[str, Any]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(ROOT)])
    done = subprocess.run([sys.executable, "-m", "eica_async", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = [json.loads(x) for x in done.stdout.splitlines() if x.startswith('{"ended_by"')]
    assert len(lines) == 1, done.stdout[-2000:]
    return lines[0]  # type: ignore[no-any-return]


@pytest.mark.timeout(200)  # the install, on a busy machine
def test_the_example_package_runs_in_one_process_and_ends_with_its_result(
        installed: Path, tmp_path: Path) -> None:
    out = eica(installed, tmp_path, "run", str(EXAMPLE / "one-process.toml"), "--virtual",
               "--duration", "30", timeout=120)
    assert out["ended_by"] == "monitor"
    r = out["result"]
    assert r["readings"] == 300
    assert r["head_applied"] > 0 and r["head_reflex_steps"] > 0  # the plan and the reflex
    assert r["head_rejected"] == 0
    assert r["latency_ms_p50"] == 0.0  # one virtual clock: delivery takes no time


@pytest.mark.zenoh
@pytest.mark.timeout(200)
def test_the_example_package_runs_in_two_processes_on_one_time_base(
        installed: Path, tmp_path: Path) -> None:
    text = (EXAMPLE / "two-process.toml").read_text(encoding="utf-8")
    cfg = tmp_path / "two-process.toml"
    cfg.write_text(text.replace("tcp/127.0.0.1:7448", f"tcp/127.0.0.1:{free_port()}")
                   .replace('"one-process.toml"', json.dumps(str(EXAMPLE / "one-process.toml"))),
                   encoding="utf-8")
    out = eica(installed, tmp_path, "launch", str(cfg), "--router", "--duration", "120",
               timeout=160)
    assert (out["ended_by"], out["node"]) == ("monitor", "acting")
    r = out["result"]
    assert r["readings"] == 300 and r["head_applied"] > 0
    # The readings were stamped in the other process: every latency is positive only
    # because both clocks count from the launcher's origin (each from its own start, the
    # earlier-started sensor's stamps would run ahead of the monitor's clock).
    assert r["latency_ms_min"] > 0
