"""The native governor core (``native/src/safety.rs`` behind ``SafetyGovernor``) gives the
former pure-Python governor's results bit for bit (``oracle_safety.py``): the same sequence
of commands (NaN, ±inf, huge, unknown names, non-numbers), reflexes, e-stops, resets,
commander losses, hardware faults and steps (tiny, zero, backwards, past the watchdog) on
the real model and on random limits, step for step: positions, velocities, mode, mask,
torque, restarts, counters and every accept/refuse answer."""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from actors.robovie import JOINT_NAMES, RobovieModel, SafetyGovernor
from actors.robovie.safety import Targets

from .oracle_safety import OracleGovernor

MODEL = RobovieModel.load()
N = len(JOINT_NAMES)


@dataclass(frozen=True)
class Limits:
    """What the governor reads of a model: names and per-joint limits."""

    names: tuple[str, ...]
    min_pos: np.ndarray
    max_pos: np.ndarray
    max_vel: np.ndarray
    max_acc: np.ndarray


@dataclass
class Measured:
    positions: np.ndarray
    hardware_error: np.ndarray


def _limits(draw: st.DrawFn) -> RobovieModel:
    """Random limits within what the model's config accepts (model.py's ranges), from
    degenerate-narrow to wide, slow to violent."""
    lo = np.array(draw(st.lists(st.floats(-2 * math.pi, 2 * math.pi), min_size=N, max_size=N)))
    width = np.array(draw(st.lists(st.sampled_from([1e-9, 1e-3, 0.5, 3.0, 4 * math.pi])
                                   | st.floats(1e-6, 6.0), min_size=N, max_size=N)))
    vmax = np.array(draw(st.lists(st.sampled_from([1.8e-5, 0.01, 2.0, 62.8])
                                  | st.floats(1.8e-5, 62.8), min_size=N, max_size=N)))
    amax = np.array(draw(st.lists(st.sampled_from([1.8e-5, 1e-3, 5.0, 17453.0])
                                  | st.floats(1.8e-5, 17453.0), min_size=N, max_size=N)))
    return cast(RobovieModel, Limits(JOINT_NAMES, lo, lo + width, vmax, amax))


models = st.just(MODEL) | st.composite(_limits)()

names = st.sampled_from(JOINT_NAMES) | st.sampled_from(["", "neck", "NECK_YAW"])
floats = (
    st.floats(allow_nan=True, allow_infinity=True)
    | st.floats(-4.0, 4.0)
    | st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, 5e-324])
)
values = floats | st.integers(-3, 3) | st.sampled_from(["1.0", None, True, np.float32(0.3)])
good = st.dictionaries(st.sampled_from(JOINT_NAMES), st.floats(-4.0, 4.0), min_size=1,
                       max_size=N)
commands = good | good | st.dictionaries(names, values, max_size=4) | st.sampled_from(
    [[("neck_yaw", 0.1)], None, 3])
holds = st.sampled_from([None, 0.0, 0.05, 0.4, math.nan, math.inf, -1.0, True, 2])
dts = (st.sampled_from([0.005, 0.005, 0.005, 0.0, 1e-6, 9.99e-5, 1e-4, -0.02, 0.25, 1.0])
       | st.floats(1e-3, 0.1))
step = st.one_of(
    # a run of steps of one dt, with or without the measured state
    st.tuples(st.just("step"), dts, st.integers(4, 40), st.booleans()),
    st.tuples(st.just("step"), st.just(0.005), st.integers(4, 40), st.just(True)),
)
move = st.one_of(
    st.tuples(st.just("command"), commands),
    st.tuples(st.just("joints"), st.lists(st.integers(0, N - 1), max_size=4, unique=True),
              floats),
    st.tuples(st.just("reflex"), commands, holds),
)
latch = st.one_of(
    st.tuples(st.just("estop")),
    st.tuples(st.just("reset"), st.sampled_from(["measured", "none", "nan", "short"])),
    st.tuples(st.just("lost")),
    st.tuples(st.just("restored")),
)
faults = st.one_of(
    st.tuples(st.just("fault"), st.integers(0, N - 1), st.sampled_from([0, 0x20, 0x04])),
    st.tuples(st.just("move"), st.integers(0, N - 1), floats),
)
# mostly motion (a latch refuses every command until its release); drawn by weight, as
# ``|`` would flatten the groups into their branches
ops = st.integers(0, 99).flatmap(
    lambda k: step if k < 35 else move if k < 75 else faults if k < 88 else latch)


def _bits(x: float) -> bytes:
    # NaNs are all one (their payload is no result); zeros keep their sign
    return b"nan" if math.isnan(x) else struct.pack("<d", x)


def _same(a: Targets, b: Targets) -> None:
    assert a.t == b.t or (math.isnan(a.t) and math.isnan(b.t))
    assert [_bits(x) for x in a.q] == [_bits(x) for x in b.q]
    assert [_bits(x) for x in a.v] == [_bits(x) for x in b.v]
    assert type(a.q) is type(b.q) is tuple and type(a.v) is tuple
    assert (a.names, a.mode, a.torque_on, a.restarted) == (b.names, b.mode, b.torque_on,
                                                           b.restarted)
    assert np.array_equal(a.write_mask, b.write_mask)
    assert not a.write_mask.flags.writeable


def _within_limits(out: Targets, model: RobovieModel) -> None:
    q = np.array(out.q)
    assert np.all(q >= model.min_pos) and np.all(q <= model.max_pos)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model=models, mode=st.sampled_from(["hold", "torque_off"]),
       watchdog=st.sampled_from([0.05, 0.2]),
       start=st.sampled_from(["none", "zeros", "wild"]),
       script=st.lists(ops, min_size=8, max_size=40))
def test_native_governor_matches_the_python_oracle(
        model: RobovieModel, mode: str, watchdog: float, start: str,
        script: list[tuple[Any, ...]]) -> None:
    initial = {"none": None, "zeros": np.zeros(N),
               "wild": np.array([math.nan, math.inf, -math.inf, 1e300, -0.0, 0.3] + [0.1] * 5)}
    gov = SafetyGovernor(model, watchdog, mode, initial=initial[start])
    ora = OracleGovernor(model, watchdog, mode, initial=initial[start])
    t = 0.0
    err = np.zeros(N, dtype=np.int64)
    pos = np.zeros(N)
    hw = err.copy()
    hw.flags.writeable = False  # as the backend hands it out: one object while unchanged
    _same(gov.step(t), ora.step(t))
    for op in script:
        kind = op[0]
        if kind == "step":
            for _ in range(op[2]):
                t += op[1]
                m = Measured(pos.copy(), hw) if op[3] else None
                out = gov.step(t, measured=m)
                _same(out, ora.step(t, measured=m))
                _within_limits(out, model)
        elif kind == "command":
            assert gov.command(t, op[1]) == ora.command(t, op[1])
        elif kind == "joints":
            vals = [op[2]] * len(op[1])
            assert gov.command_joints(t, op[1], vals) == ora.command_joints(t, op[1], vals)
        elif kind == "reflex":
            assert gov.reflex(t, op[1], op[2]) == ora.reflex(t, op[1], op[2])
        elif kind == "estop":
            gov.estop(t)
            ora.estop(t)
        elif kind == "reset":
            cur = {"measured": pos.copy(), "none": None, "short": np.zeros(3),
                   "nan": np.where(np.arange(N) % 2 == 0, math.nan, pos)}[op[1]]
            gov.reset(t, cur)
            ora.reset(t, cur)
        elif kind == "lost":
            gov.commander_lost(t)
            ora.commander_lost(t)
        elif kind == "restored":
            gov.commander_restored(t)
            ora.commander_restored(t)
        elif kind == "fault":
            err[op[1]] = op[2]
            hw = err.copy()
            hw.flags.writeable = False
        elif kind == "move":
            pos[op[1]] = op[2]  # where the servo is (a reboot restarts from there)
        assert gov.stats == ora.stats
        assert gov.mode is ora.mode and gov.estopped is ora.estopped
    _same(gov.step(t + 0.005), ora.step(t + 0.005))


def test_wrong_lengths_and_indices_are_value_errors() -> None:
    gov = SafetyGovernor(MODEL)
    with pytest.raises(ValueError, match="expected 2 values, got 1"):
        gov.command_joints(0.0, [0, 1], [0.1])
    with pytest.raises(ValueError, match="joint index 11 out of range for 11 joints"):
        gov.command_joints(0.0, [11], [0.1])
    with pytest.raises(OverflowError):
        gov.command_joints(0.0, [-1], [0.1])
    with pytest.raises(TypeError):
        gov.command_joints(0.0, [0], ["0.1"])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="hardware_error: expected 11 values, got 3"):
        gov.step(0.0, measured=Measured(np.zeros(11), np.ones(3)))
    assert gov.step(0.01).q == (0.0,) * 11  # nothing moved, nothing broke
