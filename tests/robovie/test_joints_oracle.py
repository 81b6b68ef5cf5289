"""The executer backend's native step (``BusMaster.step``: angles to counts, the bus cycle,
counts back to angles) against the former Python conversions (``oracle_joints``), on
random, NaN, inf, huge and wrong-length inputs: a servo is never sent a goal past its
raw limits, and a non-finite angle is refused and counted, never sent."""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actors.robovie import Addr, RobovieModel, SafetyGovernor, SimulatedServoBackend

from .oracle_joints import OracleJoints

EXAMPLES = int(os.environ.get("EICA_HYPOTHESIS_EXAMPLES", "60"))
MODEL = RobovieModel.load()
N = len(MODEL.joints)
REF = OracleJoints(MODEL)
LO = np.array([j.raw_limits[0] for j in MODEL.joints])
HI = np.array([j.raw_limits[1] for j in MODEL.joints])

_ANGLE = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, 1e300, -1e300, 1e-300, 3.5, -3.5, np.pi, -np.pi])
_ANGLES = st.lists(_ANGLE, min_size=N, max_size=N)


class _Targets(NamedTuple):
    """What the native step reads of ``safety.Targets``."""

    q: list[float]
    write_mask: np.ndarray | None
    torque_on: bool


@settings(max_examples=EXAMPLES, deadline=None)
@given(_ANGLES)
def test_goal_counts_match_the_oracle(q: list[float]) -> None:
    backend = SimulatedServoBackend(MODEL, seed=0)
    raw, ok = backend.master.to_raw(q)
    want_raw, want_ok = REF.to_raw(np.array(q))
    assert raw.dtype == np.int32 and ok.dtype == np.bool_
    np.testing.assert_array_equal(ok, want_ok)
    np.testing.assert_array_equal(raw, want_raw)
    assert np.all((raw[ok] >= LO[ok]) & (raw[ok] <= HI[ok]))


@settings(max_examples=max(10, EXAMPLES // 3), deadline=None)
@given(_ANGLES, st.lists(st.booleans(), min_size=N, max_size=N))
def test_a_step_never_sends_a_goal_past_the_limits_nor_a_non_finite_one(
        q: list[float], mask: list[bool]) -> None:
    backend = SimulatedServoBackend(MODEL, seed=0)
    backend.connect(0.0)
    bank = backend.line.bank
    before = bank.register(Addr.GOAL_POSITION).copy()
    state = backend.master.step(0.005, _Targets(q, np.array(mask), True))
    goals = bank.register(Addr.GOAL_POSITION)
    raw, ok = REF.to_raw(np.array(q))
    sent = ok & np.array(mask)
    np.testing.assert_array_equal(goals[sent], raw[sent])
    np.testing.assert_array_equal(goals[~sent], before[~sent])
    assert np.all((goals >= LO) & (goals <= HI))
    assert backend.master.refused_goals == int((~ok).sum())
    assert backend.health().refused_goals == int((~ok).sum())
    assert state.fresh.all() and state.torque_on and state.names == MODEL.names


@pytest.mark.parametrize("q", [[], [0.0] * (N - 1), [0.0] * (N + 1)])
def test_a_wrong_number_of_angles_is_a_value_error(q: list[float]) -> None:
    backend = SimulatedServoBackend(MODEL, seed=0)
    backend.connect(0.0)
    with pytest.raises(ValueError, match="one entry per joint"):
        backend.master.step(0.005, _Targets(q, None, True))
    with pytest.raises(ValueError, match="positions for"):
        backend.master.to_raw(q)
    with pytest.raises(TypeError):
        backend.master.step(0.005, _Targets(["x"] * N, None, True))  # type: ignore[list-item]


@pytest.mark.parametrize("as_tuple", [True, False])
@pytest.mark.parametrize("mask_kind", ["array", "list", "int_array", "none"])
def test_a_step_reads_every_form_of_targets_alike(as_tuple: bool, mask_kind: str) -> None:
    # the governor's tuple and read-only bool array are read as they are, other forms cast
    q = [0.1 * (i % 4) - 0.15 for i in range(N)]
    mask = [i % 3 != 0 for i in range(N)]
    forms: dict[str, Any] = {"array": np.array(mask), "list": mask,
                             "int_array": np.array(mask, dtype=np.int64), "none": None}
    got, want = (SimulatedServoBackend(MODEL, seed=0) for _ in range(2))
    for b in (got, want):
        b.connect(0.0)
    state = got.master.step(0.005, _Targets(tuple(q) if as_tuple else q,  # type: ignore[arg-type]
                                            forms[mask_kind], True))
    ref = want.master.step(0.005, _Targets(q, None if mask_kind == "none" else np.array(mask),
                                           True))
    np.testing.assert_array_equal(got.line.bank.register(Addr.GOAL_POSITION),
                                  want.line.bank.register(Addr.GOAL_POSITION))
    np.testing.assert_array_equal(state.positions, ref.positions)
    np.testing.assert_array_equal(state.velocities, ref.velocities)
    assert state.positions.dtype == np.float64 and state.positions.shape == (N,)
    with pytest.raises(TypeError):
        got.master.step(0.01, _Targets(("x",) * N, None, True))  # type: ignore[arg-type]


def test_the_state_in_joint_units_matches_the_oracle_along_a_motion() -> None:
    backend = SimulatedServoBackend(MODEL, seed=0)
    state = backend.connect(0.0)
    gov = SafetyGovernor(MODEL, watchdog_s=0.2)
    gov.reset(0.0, state.positions)
    bank = backend.line.bank
    cmd = {"neck_yaw": 0.8, "neck_pitch": -0.3}
    for k in range(1, 120):
        now = k * 0.005
        state = backend.step(gov.step(now, integrated=cmd, measured=state), now)
        # the servos' registers are what they answered: no line step after the read
        present = bank.register(Addr.PRESENT_POSITION)
        velocity = bank.register(Addr.PRESENT_VELOCITY)
        np.testing.assert_array_equal(state.positions, REF.positions(present))
        np.testing.assert_array_equal(state.velocities, REF.velocities(velocity))
    assert state.positions[0] == pytest.approx(0.8, abs=3e-3)
    assert state.hardware_error is backend.master.hardware_errors()
    assert not state.hardware_error.flags.writeable
    assert backend.health().cycles == 120 and backend.health().refused_goals == 0


def test_a_python_backend_builds_the_same_state_record() -> None:
    from actors.robovie import ServoState

    z = np.zeros(2)
    s = ServoState(1.0, ("a", "b"), z, z, np.ones(2, bool), np.zeros(2, np.int64), True, ())
    assert (s.t, s.names, s.torque_on, s.events) == (1.0, ("a", "b"), True, ())
