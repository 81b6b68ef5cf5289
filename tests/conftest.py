"""Settings for the whole suite."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from eica_async._core.logs import warm as warm_logging

# Deterministic and unhurried: the same examples on every run and machine (a failure is
# reproducible from the log), and no per-example deadline, which a shared, noisy machine's
# pauses of tens of ms would trip at random. For the same reason no too_slow health check: it
# times the drawing of inputs (tests/zenoh/test_codec_fast_path.py failed it at load ~12, one
# draw taking 47 s). pytest-timeout still bounds every test.
settings.register_profile("eica", derandomize=True, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("eica")

# eica imports structlog at a process's first kept log line (decision 0165); the suite
# imports it here, so that no test's timing includes that first import.
warm_logging()


# pytest's 60 s per test (pyproject) is the bound an idle machine meets; on a loaded 2-core
# machine (the suite beside stress-ng and builds, load ~30) CPU-bound tests (the evaluation's
# fixture, the noise-smoothing studies) took longer, and tests that start Python processes
# (zenoh nodes, routers, eica commands, evaluation workers) waited a minute for one to start.
# Their waits are on events with their own bounds; these only bound each whole test.
SPAWNING = ("deploy", "zenoh", "replay/test_zenoh_replay.py",
            "replay/test_gaze_zenoh_replay.py", "core/test_cli.py",
            "core/test_record_cli.py", "core/test_config_paths.py", "core/test_exit_with.py",
            "evaluation/test_evaluation_cli.py")
SPAWNING_TIMEOUT_S = 900
LOADED_TIMEOUT_S = 300


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    here = Path(__file__).parent
    for item in items:
        path = Path(str(item.path))
        rel = path.relative_to(here).as_posix() if path.is_relative_to(here) else ""
        spawning = rel.startswith(SPAWNING) or item.get_closest_marker("zenoh") is not None
        if spawning:
            # CI runs these alone, after the rest ran on two workers (.ci/run, README): their
            # waits on other processes are what a busy 2-core machine makes flaky.
            item.add_marker(pytest.mark.spawning)
        if item.get_closest_marker("timeout") is None:
            bound = SPAWNING_TIMEOUT_S if spawning else LOADED_TIMEOUT_S
            item.add_marker(pytest.mark.timeout(bound))


@pytest.fixture(autouse=True)
def _commands_leave_the_suites_logging_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    """``eica``'s ``main`` configures logging for its process, as an entry point must. Run in
    the test process it would bind structlog's cached loggers to pytest's captured stderr,
    which closes after the test: every later log line then fails ("I/O operation on closed
    file", seen in two zenoh tests after an in-process ``eica evaluate``)."""
    import eica_async._cli.cli

    monkeypatch.setattr(eica_async._cli.cli, "configure_logging", lambda *_a, **_k: None)
