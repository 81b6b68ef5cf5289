"""The bus's fast paths (plain bytes, struct and float code instead of numpy) give exactly
what the straightforward forms give: the vectorised servo step, per-packet encoding."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actors.robovie import Addr, RobovieModel, SimulatedBus
from actors.robovie import protocol as p
from actors.robovie.master import BusMaster
from actors.robovie.model import RAD_PER_COUNT, RAD_S_PER_VELOCITY_UNIT
from actors.robovie.servo import ServoBank, servo_params

EXAMPLES = int(os.environ.get("EICA_HYPOTHESIS_EXAMPLES", "60"))
N = 11
I32 = st.integers(-(2**31), 2**31 - 1)


def reference_step(bank: ServoBank, pos: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One step as the vectorised servo model computed it (numpy, float64)."""
    words = bank.table.view("<i4")
    lo = words[:, Addr.MIN_POSITION_LIMIT // 4].astype(float)
    hi = words[:, Addr.MAX_POSITION_LIMIT // 4].astype(float)
    vmax = words[:, Addr.VELOCITY_LIMIT // 4] * (RAD_S_PER_VELOCITY_UNIT / RAD_PER_COUNT)
    tau = np.array([j.lag_tau_s for j in RobovieModel.load().joints])
    k = -np.expm1(-dt / tau) / dt * (bank.table[:, Addr.TORQUE_ENABLE] == 1)
    goal = np.minimum(np.maximum(words[:, Addr.GOAL_POSITION // 4], lo), hi)
    vel = (goal - pos) * k
    np.minimum(np.maximum(vel, -vmax, out=vel), vmax, out=vel)
    return pos + vel * dt, vel


@settings(max_examples=EXAMPLES, deadline=None)
@given(goals=st.lists(st.integers(-5000, 9000), min_size=N, max_size=N),
       torque=st.lists(st.booleans(), min_size=N, max_size=N),
       dt=st.sampled_from([0.001, 0.005, 0.0123]), steps=st.integers(1, 4),
       rounds=st.integers(1, 3))
def test_servo_step_is_bit_identical_to_the_vectorised_model(
        model: RobovieModel, goals: list[int], torque: list[bool], dt: float, steps: int,
        rounds: int) -> None:
    bank = ServoBank([servo_params(j, 0.1 * i) for i, j in enumerate(model.joints)])
    pos = np.array(bank.motor_positions)
    for i in range(N):
        bank.write(i, Addr.TORQUE_ENABLE, bytes((torque[i],)))
        bank.write(i, Addr.GOAL_POSITION, goals[i].to_bytes(4, "little", signed=True))
    for r in range(rounds):
        vel = np.zeros(N)
        for _ in range(steps):
            pos, vel = reference_step(bank, pos, dt)
        if r % 2:
            for _ in range(steps):
                bank.step(dt)
        else:
            bank.step_n(dt, steps)
        assert list(bank.motor_positions) == pos.tolist()  # bit for bit
        words = bank.table.view("<i4")
        assert words[:, Addr.PRESENT_POSITION // 4].tolist() == np.rint(pos).astype(int).tolist()
        assert words[:, Addr.PRESENT_VELOCITY // 4].tolist() == np.rint(
            vel * (RAD_PER_COUNT / RAD_S_PER_VELOCITY_UNIT)).astype(int).tolist()


def _bus(model: RobovieModel) -> SimulatedBus:
    return SimulatedBus(ServoBank([servo_params(j) for j in model.joints]), model.bus.cycle_s)


@settings(max_examples=EXAMPLES, deadline=None)
@given(data=st.lists(st.binary(min_size=20, max_size=20), min_size=N, max_size=N),
       stuffed=st.lists(st.integers(0, 17), max_size=3), alerts=st.sets(st.integers(0, N - 1)),
       order=st.permutations(list(range(1, N + 1))), subset=st.integers(1, N),
       stranger=st.booleans())
def test_sync_read_answer_equals_per_packet_encoding(
        model: RobovieModel, data: list[bytes], stuffed: list[int], alerts: set[int],
        order: list[int], subset: int, stranger: bool) -> None:
    bus = _bus(model)
    bus.receive(p.ping(1), 0.0)  # runs the step due at t=0, which writes the present registers
    bank = bus.bank
    for i, d in enumerate(data):
        raw = bytearray(d)
        for at in stuffed if i % 2 else []:
            raw[at : at + 3] = b"\xff\xff\xfd"  # forces byte stuffing
        bank.table[i, 116:136] = np.frombuffer(bytes(raw), dtype=np.uint8)
    for i in alerts:
        bank.table[i, Addr.HARDWARE_ERROR_STATUS] = 0x20
    for ids in (list(range(1, N + 1)), order[:subset] + ([200] if stranger else [])):
        replies = bus.receive(p.sync_read(116, 20, ids), 0.001)
        got = b"".join(r.data for r in replies)
        want = b"".join(
            p.encode_status(s, p.ALERT_BIT if s - 1 in alerts else 0,
                            bank.table[s - 1, 116:136].tobytes())
            for s in ids if s != 200)
        assert got == want


class _Wire:
    """A link that keeps what the master sends and answers nothing."""

    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def send(self, data: bytes, t: float) -> float:
        self.sent.append(data)
        return t

    def read_until(self, deadline: float) -> tuple[bytes, float]:
        return b"", -1.0

    def clear_rx(self) -> int:
        return 0

    def transfer_time(self, nbytes: int) -> float:
        return 0.0


@settings(max_examples=EXAMPLES, deadline=None)
@given(goals=st.lists(st.one_of(I32, st.sampled_from([-3, -0x20003, 0x00FDFFFF, -769])),
                      min_size=N, max_size=N),
       mask=st.lists(st.booleans(), min_size=N, max_size=N) | st.none())
def test_goal_sync_write_equals_the_generic_encoder(goals: list[int],
                                                     mask: list[bool] | None) -> None:
    wire = _Wire()
    master = BusMaster(wire, range(1, N + 1), 0.005)
    m = None if mask is None else np.array(mask)
    master.write_goals(np.array(goals, dtype=np.int32), m, 0.0)
    items = [(i + 1, g.to_bytes(4, "little", signed=True)) for i, g in enumerate(goals)
             if mask is None or mask[i]]
    assert wire.sent == ([p.sync_write(116, 4, items)] if items else [])


@pytest.mark.parametrize("goals", [np.arange(N) * 1.7 - 3.2, np.arange(N) + 2**32 + 5])
def test_goals_of_another_dtype_are_cast_as_into_an_int32_field(goals: np.ndarray) -> None:
    wire = _Wire()
    BusMaster(wire, range(1, N + 1), 0.005).write_goals(goals, None, 0.0)
    cast = goals.astype(np.int32)
    assert wire.sent == [p.sync_write(116, 4, [
        (i + 1, int(g).to_bytes(4, "little", signed=True)) for i, g in enumerate(cast)])]


@settings(max_examples=EXAMPLES, deadline=None)
@given(head=st.binary(max_size=40), rest=st.binary(min_size=1, max_size=80))
def test_crc_continues_from_a_prefix(head: bytes, rest: bytes) -> None:
    start = p.crc16_fast(head) if head else 0
    assert p.crc16_fast(rest, start) == p.crc16(head + rest)


def test_cycle_reports_are_read_only_and_keep_their_values(model: RobovieModel) -> None:
    from actors.robovie import SimulatedBusBackend

    backend = SimulatedBusBackend(model)
    backend.connect(0.0)
    first = backend.master.cycle(0.01, np.array([j.to_raw(0.2) for j in model.joints],
                                                dtype=np.int32))
    before = first.present_raw.copy(), first.goal_raw.copy()
    for k in range(2, 40):
        backend.master.cycle(0.005 * k)
    assert first.present_raw.tolist() == before[0].tolist()
    assert first.goal_raw.tolist() == before[1].tolist()
    for arr in (first.fresh, first.goal_raw, first.present_raw, first.velocity_raw):
        assert not arr.flags.writeable


@settings(max_examples=EXAMPLES, deadline=None)
@given(moves=st.lists(st.tuples(st.integers(0, N - 1), st.integers(-600, 600)), max_size=6),
       torque_off=st.sets(st.integers(0, N - 1), max_size=2),
       steps=st.lists(st.integers(1, 4), min_size=4, max_size=12))
def test_servos_left_alone_at_rest_step_as_the_vectorised_model(
        model: RobovieModel, moves: list[tuple[int, int]], torque_off: set[int],
        steps: list[int]) -> None:
    """Servos at their goals are not stepped (see ``ServoBank.step_n``); positions and
    present registers still equal the reference at every round while goals change under
    them (by the bus's register path) and torque is switched (the table path)."""
    dt = 0.005
    bank = ServoBank([servo_params(j, 0.1 * i) for i, j in enumerate(model.joints)])
    for i in range(N):
        bank.write(i, Addr.TORQUE_ENABLE, b"\x01")
    pos = np.array(bank.motor_positions)
    words = bank.table.view("<i4")
    for r, n in enumerate(steps):
        if r % 3 == 1 and moves:  # a goal moves away from where its servo rests
            i, delta = moves[r % len(moves)]
            goal = bank.table.view("<i4")[:, Addr.GOAL_POSITION // 4].tolist()
            goal[i] += delta
            recs = b"".join(bytes((k,)) + g.to_bytes(4, "little", signed=True)
                            for k, g in enumerate(goal))
            bank.write_all(int(Addr.GOAL_POSITION), 4, recs)
        if r == len(steps) // 2:
            for i in torque_off:
                bank.write(i, Addr.TORQUE_ENABLE, b"\x00")
        if r == 1:
            # a stale velocity in a servo that rests, then any write to its table: the step
            # that follows writes its present registers again, as every step did
            words[N - 1, Addr.PRESENT_VELOCITY // 4] = 77
            bank.write(N - 1, Addr.LED, b"\x01")
        vel = np.zeros(N)
        for _ in range(n):
            pos, vel = reference_step(bank, pos, dt)
        bank.step_n(dt, n)
        assert list(bank.motor_positions) == pos.tolist()
        assert words[:, Addr.PRESENT_POSITION // 4].tolist() == np.rint(pos).astype(int).tolist()
        assert words[:, Addr.PRESENT_VELOCITY // 4].tolist() == np.rint(
            vel * (RAD_PER_COUNT / RAD_S_PER_VELOCITY_UNIT)).astype(int).tolist()


@settings(max_examples=EXAMPLES, deadline=None)
@given(rows=st.lists(st.lists(st.floats(-1.0, 1.0), min_size=N, max_size=N), min_size=1,
                     max_size=4),
       keep=st.lists(st.booleans(), min_size=N, max_size=N))
def test_goal_counts_from_plain_floats_equal_the_vectorised_conversion(
        model: RobovieModel, rows: list[list[float]], keep: list[bool]) -> None:
    from actors.robovie import SimulatedBusBackend

    backend = SimulatedBusBackend(model)
    lo, hi = model.min_pos, model.max_pos
    last: list[float] | None = None
    for row in rows:
        q = np.minimum(np.maximum(np.array(row) * np.maximum(-lo, hi), lo), hi).tolist()
        if last is not None:  # some joints keep their last position
            q = [a if k else b for a, b, k in zip(last, q, keep, strict=True)]
        last = q
        assert backend._raw_of(tuple(q)) == backend.to_raw(np.array(q)).tolist()


def test_a_command_by_joint_index_equals_one_by_name(model: RobovieModel) -> None:
    from actors.robovie import SafetyGovernor
    from actors.robovie.model import NECK_JOINTS

    by_name, by_index = SafetyGovernor(model), SafetyGovernor(model)
    idx = [model.index(n) for n in NECK_JOINTS]
    for k, vals in enumerate([(0.3, -0.2, 0.0), (2.0, -1.5, 0.4), (-0.1, 0.1, -0.01)]):
        assert by_name.command(0.1 * k, dict(zip(NECK_JOINTS, vals, strict=True)))
        assert by_index.command_joints(0.1 * k, idx, vals)
        a, b = by_name.step(0.1 * k + 0.05), by_index.step(0.1 * k + 0.05)
        assert a.q == b.q and a.v == b.v and a.mode is b.mode
    by_name.estop(1.0)
    by_index.estop(1.0)
    assert not by_name.command(1.0, {"neck_yaw": 0.1})
    assert not by_index.command_joints(1.0, idx[:1], (0.1,))
    assert by_name.stats == by_index.stats


def reference_advance(q: list[float], v: list[float], target: list[float], dt: float,
                      lo: list[float], hi: list[float], vmax: list[float],
                      amax: list[float]) -> None:
    """The governor's per-joint step as it was written before joints at rest at their target
    were skipped (every joint that is not holding at rest goes through the whole step)."""
    sqrt = math.sqrt
    dt2 = dt * dt
    for i, goal in enumerate(target):
        hold = goal != goal
        vi = v[i]
        if hold and vi == 0.0:
            continue
        qi, a, vm = q[i], amax[i], vmax[i]
        if hold:
            toward = 0.0
        else:
            err = goal - qi
            d = err if err >= 0.0 else -err
            r = a * (sqrt(dt2 + 2.0 * d / a) - dt)
            r = r if r < vm else vm
            toward = r if err > 0.0 else (-r if err < 0.0 else 0.0)
        lo_v = vi - a * dt
        lo_v = lo_v if lo_v > -vm else -vm
        hi_v = vi + a * dt
        hi_v = hi_v if hi_v < vm else vm
        dh = hi[i] - qi
        rh = a * (sqrt(dt2 + 2.0 * (dh if dh > 0.0 else 0.0) / a) - dt)
        hi_v = hi_v if hi_v < rh else rh
        hi_v = hi_v if hi_v > lo_v else lo_v
        dl = qi - lo[i]
        rl = -(a * (sqrt(dt2 + 2.0 * (dl if dl > 0.0 else 0.0) / a) - dt))
        lo_v = lo_v if lo_v > rl else rl
        lo_v = lo_v if lo_v < hi_v else hi_v
        v_new = toward if toward > lo_v else lo_v
        v_new = v_new if v_new < hi_v else hi_v
        q_new = qi + v_new * dt
        q_new = q_new if q_new > lo[i] else lo[i]
        q_new = q_new if q_new < hi[i] else hi[i]
        v[i] = (q_new - qi) / dt
        q[i] = q_new


# where a joint rests: at a limit, a hair inside it (on either side of the a·dt²·1e-12 bound
# of the shortcut), anywhere inside, at ±0.0
_GAPS = st.sampled_from([0.0, 1e-300, 1e-18, 1e-16, 4e-16, 1e-15, 1e-12, 1e-9, 0.5])


@settings(max_examples=EXAMPLES * 4, deadline=None)
@given(gaps=st.lists(st.tuples(_GAPS, st.booleans(), st.booleans()), min_size=N, max_size=N),
       dt=st.floats(1e-4, 0.2), amax=st.floats(1e-3, 1e4), moving=st.sets(st.integers(0, N - 1)))
def test_joints_at_rest_at_their_target_step_as_the_whole_step(
        model: RobovieModel, gaps: list[tuple[float, bool, bool]], dt: float, amax: float,
        moving: set[int]) -> None:
    from actors.robovie import SafetyGovernor

    gov = SafetyGovernor(model)
    gov._amax = [amax] * N
    gov._rest_ok = [True] * N
    lo, hi = gov._lo, gov._hi
    q = []
    for i, (gap, upper, negzero) in enumerate(gaps):
        x = (hi[i] - gap * (hi[i] - lo[i])) if upper else (lo[i] + gap * (hi[i] - lo[i]))
        q.append(-0.0 if negzero and lo[i] < 0.0 < hi[i] else x)
    q = [min(max(x, a), b) for x, a, b in zip(q, lo, hi, strict=True)]
    v = [0.1 if i in moving else 0.0 for i in range(N)]
    target = list(q)
    gov._q, gov._v = list(q), list(v)
    gov._advance(target, dt)
    reference_advance(q, v, target, dt, lo, hi, gov._vmax, gov._amax)
    assert [math.copysign(1.0, x) * abs(x) for x in gov._q] == q
    assert [(x, math.copysign(1.0, x)) for x in gov._v] == [(x, math.copysign(1.0, x)) for x in v]
    assert [math.copysign(1.0, x) for x in gov._q] == [math.copysign(1.0, x) for x in q]
