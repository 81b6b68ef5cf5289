"""``eica launch`` forks its children (decision 0162): zenoh survives that fork, a forked
child shows its own command line and stops with its launcher; ``exec`` is still there."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import psutil
import pytest
from deploy_helpers import PATIENCE_S, Procs, distributed_config, eica, group_pids, wait_until
from zenoh_helpers import child_env, free_port

pytestmark = pytest.mark.zenoh

# What the launcher has done when it forks: checked the config (zenoh configs built),
# imported the node's modules, its transport and the router command, opened no session.
# The child then opens one and must get its own samples; so must the parent, after the fork.
_FORK_SCRIPT = textwrap.dedent("""
    import os, sys, threading
    import zenoh
    from eica_async import load_config
    from eica_async._cli.launch import Child, preload, router_argv
    from eica_async._core.registry import ComponentRegistry
    from transports.zenoh.settings import ZenohSettings

    def round_trip(port):
        settings = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",))
        session = zenoh.open(settings.to_zenoh_config())
        got = threading.Event()
        sub = session.declare_subscriber("fork/check", lambda sample: got.set())
        ok = False
        for _ in range(50):
            session.put("fork/check", b"x")
            if got.wait(0.2):
                ok = True
                break
        sub.undeclare()
        session.close()
        return ok

    config = load_config(sys.argv[3], ComponentRegistry.with_plugins())
    words, _ = config.transport.cls.router_command(config.transport.chosen, sys.argv[3],
                                                   ["tcp/127.0.0.1:7447"])
    preload(config, [Child("router", router_argv(words))])
    assert "transports.zenoh.transport" in sys.modules and "transports.zenoh.cli" in sys.modules
    threads = len(os.listdir("/proc/self/task"))
    if threads != 1:
        sys.exit(f"{threads} threads before the fork: they would not survive it")
    pid = os.fork()
    if pid == 0:
        os._exit(0 if round_trip(int(sys.argv[1])) else 3)
    status = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
    if status != 0:
        sys.exit(f"the forked child's session failed: exit {status}")
    sys.exit(0 if round_trip(int(sys.argv[2])) else 4)
""")


@pytest.mark.skipif(sys.platform != "linux", reason="the launcher forks on Linux only")
def test_zenoh_works_in_a_child_forked_after_the_launchers_imports(tmp_path: Path) -> None:
    script = tmp_path / "fork_check.py"
    script.write_text(_FORK_SCRIPT, encoding="utf-8")
    config, _ = distributed_config(tmp_path)
    done = subprocess.run([sys.executable, str(script), str(free_port()), str(free_port()),
                           str(config)],
                          env=child_env(), capture_output=True, text=True, timeout=PATIENCE_S)
    assert done.returncode == 0, done.stderr[-2000:]


@pytest.mark.skipif(sys.platform != "linux", reason="the launcher forks on Linux only")
def test_launched_groups_are_forks_that_show_their_own_command(procs: Procs,
                                                               tmp_path: Path) -> None:
    config, _ = distributed_config(tmp_path)
    launch = procs.start(eica("launch", str(config), "--router"), tmp_path / "launch.log")
    # group_pids reads each child's command line: a fork shows the `eica node` it runs
    pids = wait_until(lambda: (p := group_pids(launch.pid)) and len(p) == 3 and p,
                      2 * PATIENCE_S, "three group processes")
    for group, pid in pids.items():
        proc = psutil.Process(pid)
        assert proc.ppid() == launch.pid
        assert os.getsid(pid) == pid, "a session of its own (Ctrl-C reaches the launcher only)"
        # named right after its command line: an exec'd python would stay 'python'
        wait_until(lambda: proc.name() == f"eica {group}"[:15], PATIENCE_S,  # noqa: B023
                   f"{group}'s process name")
    launch.proc.send_signal(signal.SIGTERM)
    assert launch.proc.wait(PATIENCE_S) == 0, launch.text()[-2000:]
    assert not any(psutil.pid_exists(p) and psutil.Process(p).status() != "zombie"
                   for p in pids.values())
    assert "Traceback" not in launch.text(), launch.text()[-3000:]


@pytest.mark.timeout(300)
def test_exec_spawn_runs_and_a_wrong_method_is_one_line(tmp_path: Path) -> None:
    cfg, _ = distributed_config(tmp_path)
    env = child_env()
    env["EICA_LAUNCH_SPAWN"] = "exec"
    done = subprocess.run(eica("launch", str(cfg), "--router", "--duration", "2"), env=env,
                          capture_output=True, text=True, timeout=200)
    assert done.returncode == 0, done.stderr[-2000:]
    env["EICA_LAUNCH_SPAWN"] = "spoon"
    bad = subprocess.run(eica("launch", str(cfg), "--duration", "2"), env=env,
                         capture_output=True, text=True, timeout=200)
    assert bad.returncode == 2
    assert "EICA_LAUNCH_SPAWN='spoon': expected 'fork' or 'exec'" in bad.stderr
    assert "Traceback" not in bad.stderr


def _spawn_and_wait(argv: list[str]) -> tuple[type, int]:
    import anyio

    from eica_async._cli.launch import spawn

    async def main() -> tuple[type, int]:
        proc = await spawn(argv)
        return type(proc), await proc.wait()

    return anyio.run(main)


@pytest.mark.skipif(sys.platform != "linux", reason="the launcher forks on Linux only")
def test_a_forked_child_runs_the_command_and_reports_its_status(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from eica_async._cli import launch

    monkeypatch.delenv("EICA_LAUNCH_SPAWN", raising=False)
    monkeypatch.setattr(launch.threading, "active_count", lambda: 1)
    kind, code = _spawn_and_wait([sys.executable, "-m", "eica_async", "--help"])
    assert (kind, code) == (launch.ForkedProcess, 0)
    kind, code = _spawn_and_wait([sys.executable, "-m", "eica_async", "no-such-command"])
    assert (kind, code) == (launch.ForkedProcess, 2)  # argparse's usage error, as exec'd


def test_a_launcher_running_threads_starts_a_new_interpreter(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from eica_async._cli import launch

    monkeypatch.setattr(launch.threading, "active_count", lambda: 2)
    kind, code = _spawn_and_wait([sys.executable, "-m", "eica_async", "--help"])
    assert kind is not launch.ForkedProcess
    assert code == 0
