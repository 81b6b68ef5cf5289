"""The servo line on its own native thread (real time, decision 0148).

Every wait here is bounded (``until``) and no assertion is about how long something took:
the thread's pace is the OS's, the outcomes checked are not.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from actors.robovie import (
    Addr,
    FaultConfig,
    HwError,
    RobovieModel,
    SafetyGovernor,
    SimulatedServoBackend,
)
from actors.robovie.executer import RobovieExecuter, RobovieExecuterParams
from actors.robovie.safety import Targets
from eica_async import ActorContext, Bus, RealClock, VirtualClock
from eica_async import native as _native
from transports.inproc import InProcTransport

PERIOD = 0.002


def until(cond: Callable[[], bool], what: str, limit_s: float = 20.0) -> None:
    """Wait for ``cond`` (polling; a bounded wait, not a timing check)."""
    end = time.monotonic() + limit_s
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"never happened: {what}")
        time.sleep(0.001)


def cycles_run(backend: SimulatedServoBackend) -> int:
    return int(backend.master.line_stats()[0])


def more_cycles(backend: SimulatedServoBackend, n: int) -> None:
    start = cycles_run(backend)
    until(lambda: cycles_run(backend) >= start + n, f"{n} more line cycles")


@pytest.fixture
def line(model: RobovieModel) -> Iterator[tuple[SimulatedServoBackend, SafetyGovernor]]:
    backend = SimulatedServoBackend(model, seed=0)
    state = backend.connect(0.0)
    gov = SafetyGovernor(model, watchdog_s=0.2)
    gov.reset(0.0, state.positions)
    assert backend.start_line(backend.master.t, 10.0)
    try:
        yield backend, gov
    finally:
        backend.stop_line()


def goals(backend: SimulatedServoBackend) -> np.ndarray:
    return backend.line.bank.register(Addr.GOAL_POSITION)


def targets(model: RobovieModel, q: list[float], torque_on: bool = True) -> Targets:
    gov = SafetyGovernor(model)
    t = gov.step(0.0)
    return t._replace(q=tuple(q), torque_on=torque_on)


def test_posted_goals_reach_the_servos_and_the_state_comes_back(
        line: tuple[SimulatedServoBackend, SafetyGovernor], model: RobovieModel) -> None:
    backend, _ = line
    q = [0.0] * len(model.joints)
    yaw = model.index("neck_yaw")
    q[yaw] = 0.3
    backend.post(targets(model, q), backend.master.t)
    want = model.joints[yaw].zero_raw + model.joints[yaw].direction * round(0.3 / (2 * math.pi
                                                                                  / 4096))
    until(lambda: goals(backend)[yaw] == want, "the posted goal written")
    seen: list[Any] = []
    def followed() -> bool:
        seen.append(backend.latest())
        return seen[-1] is not None and seen[-1].positions[yaw] > 0.1

    until(followed, "the state following the goal")
    assert seen[-1].names == model.names and seen[-1].torque_on


def test_a_goal_past_a_limit_is_never_written(
        line: tuple[SimulatedServoBackend, SafetyGovernor], model: RobovieModel) -> None:
    backend, _ = line
    lo = np.array([j.raw_limits[0] for j in model.joints])
    hi = np.array([j.raw_limits[1] for j in model.joints])
    for q in (1e6, -1e6, math.nan, math.inf):
        backend.post(targets(model, [q] * len(model.joints)), backend.master.t)
        more_cycles(backend, 3)
        g = goals(backend)
        assert ((lo <= g) & (g <= hi)).all()
    assert backend.master.refused_goals > 0  # the non-finite ones, counted, never sent


def test_a_bad_post_is_the_same_error_as_a_bad_step(
        line: tuple[SimulatedServoBackend, SafetyGovernor], model: RobovieModel) -> None:
    backend, _ = line
    other = SimulatedServoBackend(model, seed=0)
    other.connect(0.0)
    short = targets(model, [0.0, 0.0])
    for bad, why in ((short, "could not broadcast"),
                     (short._replace(write_mask=None), "one entry per joint")):
        with pytest.raises(ValueError, match=why) as posted:
            backend.post(bad, 0.0)
        with pytest.raises(ValueError, match=why) as stepped:
            other.step(bad, 0.0)
        assert str(posted.value) == str(stepped.value)
    with pytest.raises(TypeError):
        backend.post(targets(model, ["a"] * len(model.joints)), 0.0)  # type: ignore[list-item]


def test_faults_detected_on_the_thread_reach_the_caller_once(
        line: tuple[SimulatedServoBackend, SafetyGovernor]) -> None:
    backend, _ = line
    backend.line.bank.raise_hw_error(2, HwError.OVERLOAD)
    events: list[Any] = []

    def collect() -> bool:
        s = backend.latest()
        if s is not None:
            events.extend(s.events)
            return bool(s.hardware_error[2] == HwError.OVERLOAD)
        return False

    until(collect, "the hardware error in the state")
    more_cycles(backend, 3)
    collect()
    assert [(e.kind.value, e.servo_id) for e in events] == [
        ("hardware_error", backend.model.servo_ids[2])]
    assert backend.health().servos[2].writes_blocked


def test_goals_older_than_the_watchdog_are_not_written(model: RobovieModel) -> None:
    backend = SimulatedServoBackend(model, seed=0)
    backend.connect(0.0)
    t0 = backend.master.t
    assert backend.start_line(t0, 0.05)
    try:
        before = goals(backend).copy()
        backend.post(targets(model, [0.4] * len(model.joints)), t0 - 1.0)  # long stale
        until(lambda: backend.master.line_stats()[2] == 1, "the stale post counted")
        more_cycles(backend, 2)
        assert (goals(backend) == before).all()
    finally:
        backend.stop_line()


def test_a_direct_write_takes_the_place_of_the_posted_goals(
        line: tuple[SimulatedServoBackend, SafetyGovernor], model: RobovieModel) -> None:
    backend, _ = line
    backend.post(targets(model, [0.0] * len(model.joints)), backend.master.t)
    more_cycles(backend, 2)
    backend.master.torque_all(False, backend.master.t)  # the e-stop's torque off
    more_cycles(backend, 5)
    assert not backend.master.torque_on
    assert (backend.line.bank.register(Addr.TORQUE_ENABLE, 1) == 0).all()


def test_stop_joins_the_thread_and_later_calls_say_so(model: RobovieModel) -> None:
    backend = SimulatedServoBackend(model, seed=0)
    backend.connect(0.0)
    master = backend.master
    assert backend.start_line(master.t, 1.0)
    assert master.line_running
    with pytest.raises(ValueError, match="already running"):
        master.start_line(master.t, 1.0)
    with pytest.raises(ValueError, match="stop_line first"):
        master.set_joints(model.names, [0] * 11, [1] * 11, [0] * 11, [1] * 11, 1.0, 1.0)
    more_cycles(backend, 2)
    backend.stop_line()
    assert not master.line_running
    backend.stop_line()  # twice is harmless
    n = master.line_stats()[0]
    assert n >= 2
    time.sleep(0.02)
    assert master.line_stats()[0] == n  # joined: nothing cycles any more
    with pytest.raises(_native.LineStopped, match="not running"):
        backend.post(targets(model, [0.0] * 11), master.t)
    with pytest.raises(_native.LineStopped):
        backend.latest()
    backend.step(targets(model, [0.0] * 11), master.t + 0.01)  # stepped by the caller again


@pytest.mark.parametrize("bad", [math.nan, -1.0, 0.0, math.inf])
def test_start_refuses_bad_periods(model: RobovieModel, bad: float) -> None:
    backend = SimulatedServoBackend(model, seed=0)
    with pytest.raises(ValueError, match="must be a positive number"):
        backend.master.start_line(0.0, 1.0, bad)
    with pytest.raises(ValueError, match="must be a positive number"):
        backend.master.start_line(0.0, bad)
    assert not backend.master.line_running


def test_a_line_with_fault_injection_stays_with_its_caller(model: RobovieModel) -> None:
    for faults in (FaultConfig(drop_p=0.1), FaultConfig(overload_p=0.01)):
        backend = SimulatedServoBackend(model, faults=faults, seed=0)
        backend.connect(0.0)
        assert not backend.start_line(backend.master.t, 1.0)
        with pytest.raises(ValueError, match="Python hooks"):
            backend.master.start_line(backend.master.t, 1.0)


def _executer(clock: Any) -> RobovieExecuter:
    bus = Bus(InProcTransport(), "robovie")
    ctx = ActorContext("executer", "test", "motion", clock, bus, np.random.default_rng(0),
                       lambda: None)
    ex = RobovieExecuter(ctx, RobovieExecuterParams())
    _run(ex.on_start())
    return ex


def _run(coro: Any) -> None:
    with pytest.raises(StopIteration):
        coro.send(None)


def test_the_executer_paces_the_line_in_real_time_and_stops_it() -> None:
    ex = _executer(RealClock())
    master = ex.backend.master  # type: ignore[attr-defined]
    assert master.line_running
    _run(ex.step())  # posts and takes the latest state
    until(lambda: master.line_stats()[0] >= 3, "line cycles")
    _run(ex.step())
    _run(ex.on_stop())
    assert not master.line_running


def test_a_failing_executer_stops_its_line_before_a_restart() -> None:
    from eica_async._core.supervision import close_inputs

    ex = _executer(RealClock())
    master = ex.backend.master  # type: ignore[attr-defined]
    assert master.line_running
    close_inputs(ex)  # what supervision does with a failed actor
    assert not master.line_running


def test_in_virtual_time_the_executer_steps_the_line_itself() -> None:
    ex = _executer(VirtualClock())
    master = ex.backend.master  # type: ignore[attr-defined]
    assert not master.line_running
    before = master.cycles
    _run(ex.step())
    assert master.cycles == before + 1
