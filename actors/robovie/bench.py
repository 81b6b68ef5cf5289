"""Benchmarks of the servo line (wall clock is read here, and only here).

``bench_servo_line()`` returns the figures for ``eica bench servo-line --json``:

- ``virtual_cycles_per_s``: full 11-joint cycles (sync write of the goals + sync
  read of 20 bytes per servo; every packet encoded, framed, CRC-checked and
  parsed on both sides; the servos stepped) in virtual time on one core; best of
  5 runs of 5,000 cycles; ``virtual_cycles_per_cpu_s`` the same per CPU second of this
  process (the figure to trust on a shared, loaded machine).
- ``realtime_cpu_percent_200hz``: CPU used by the servo line at 200 Hz in real time for
  3 s as the executer runs it live: the line on its own native thread reading the state
  every cycle, the executer posting goals (each written once) and taking the state at
  50 Hz (``time.process_time`` over wall time),
  % of a core: the median of twelve 0.25 s windows (see ``realtime_cpu_percent``).
- ``command_to_servo_p99_us``: real-clock latency through the executer actor: from
  its step taking a head command off its input stream to that cycle's sync-write
  packet reaching the simulated servo line, p99 over 2,000 cycles.
- ``governor_to_servo_p99_us``: the same from goals handed to ``SafetyGovernor.step``
  to the sync-write packet leaving the master onto the simulated link.
- ``link_transfer_us``: the simulated link's own transfer time of that sync-write
  packet at the configured baud rate (virtual; add it to the latency above).
"""

from __future__ import annotations

import math
import time
from collections.abc import Coroutine
from typing import Any, NamedTuple

import numpy as np

from .hal import SimulatedServoBackend
from .model import RobovieModel
from .protocol import Instruction
from .safety import SafetyGovernor


def _goal_sequence(model: RobovieModel, n: int) -> np.ndarray:
    """(n, 11) raw goals: a slow sine inside every joint's range (goals change every cycle)."""
    lo = np.array([j.raw_limits[0] for j in model.joints], dtype=float)
    hi = np.array([j.raw_limits[1] for j in model.joints], dtype=float)
    phase = np.linspace(0.0, 2.0 * np.pi, n)[:, None] + np.arange(len(model.joints))
    out: np.ndarray = np.rint(lo + (hi - lo) * (0.5 + 0.4 * np.sin(phase))).astype(np.int32)
    return out


def virtual_cycles_per_s(model: RobovieModel, cycles: int = 5_000, repeats: int = 5) -> float:
    """Best of ``repeats`` runs of ``cycles`` cycles (timeit's rule: the best run is the one
    least disturbed by other load on a shared machine)."""
    return _virtual_cycles(model, cycles, repeats)[0]


def _virtual_cycles(model: RobovieModel, cycles: int, repeats: int) -> tuple[float, float]:
    """(best cycles per wall second, best cycles per CPU second of this process)."""
    backend = SimulatedServoBackend(model, seed=0)
    master = backend.master
    goals = list(_goal_sequence(model, 1000))  # rows, so the loop does not index numpy
    dt = model.servo_line.cycle_s
    master.cycle(0.0, goals[0])  # warm the caches
    best, best_cpu = 0.0, 0.0
    k = 0
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(cycles):
            k += 1
            master.cycle(k * dt, goals[k % 1000])
        best = max(best, cycles / (time.perf_counter() - t0))
        best_cpu = max(best_cpu, cycles / max(time.process_time() - c0, 1e-9))
    return best, best_cpu


class _Goals(NamedTuple):
    """What the line takes of the governor's ``Targets``."""

    q: tuple[float, ...]
    write_mask: None
    torque_on: bool


def realtime_cpu_percent(model: RobovieModel, hz: float = 200.0, seconds: float = 3.0,
                         windows: int = 12, post_hz: float = 50.0) -> float:
    """CPU % of one core for the servo line at ``hz`` in real time as the executer runs it
    live (decision 0148): the line on its own thread, each cycle a sync read of the state
    and, after each post, a sync write of the goals posted, while this thread, as the
    executer at ``post_hz`` (its rate in ``configs/gaze.toml``), posts new goals (a slow
    sine, as radians) and takes the latest state. Process CPU time over wall time per
    window of ``seconds / windows``, the median window.

    Why windows: on this shared VM the host now and then stops the process in mid-cycle for
    15–70 ms, which the guest counts as CPU time of that one cycle (seen with no page fault
    and no context switch in it); such a stop lands in one window and does not move the
    median, while every cycle of every window still does all its work.
    """
    backend = SimulatedServoBackend(model, seed=0)
    master = backend.master
    backend.connect(0.0)
    goals = [_Goals(tuple(j.from_raw(int(r)) for j, r in zip(model.joints, row, strict=True)),
                    None, True)
             for row in _goal_sequence(model, 1000)]
    period, post_period = 1.0 / hz, 1.0 / post_hz
    window_s = seconds / windows
    shares = []
    k = 0
    start = time.perf_counter()
    t0 = master.t + period  # line time goes on from the connect's
    master.start_line(t0, 1.0, period)
    try:
        for w in range(windows):
            wall0, cpu0 = time.perf_counter(), time.process_time()
            end = start + (w + 1) * window_s
            while True:
                backend.post(goals[k % 1000], t0 + k * post_period)  # type: ignore[arg-type]
                backend.latest()
                k += 1
                delay = start + k * post_period - time.perf_counter()
                if start + k * post_period >= end:
                    break
                if delay > 0:
                    time.sleep(delay)
            delay = end - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            shares.append(100.0 * (time.process_time() - cpu0) / (time.perf_counter() - wall0))
        cycles = master.line_stats()[0]
    finally:
        master.stop_line()
    if cycles < 0.5 * seconds * hz:
        raise RuntimeError(f"the servo line ran {cycles} cycles in {seconds} s at {hz} Hz")
    return float(np.median(shares))


def command_to_servo_us(model: RobovieModel, cycles: int = 2000) -> tuple[float, float]:
    """(p99 µs from governor input to the goal packet on the servo line, link transfer µs)."""
    backend = SimulatedServoBackend(model, seed=0)
    state = backend.connect(0.0)
    gov = SafetyGovernor(model, watchdog_s=0.2)
    gov.reset(0.0, state.positions)
    dt = model.servo_line.cycle_s
    samples = np.empty(cycles)
    line = backend.line
    for k in range(cycles):
        now = (k + 1) * dt
        cmd = {"neck_yaw": 0.5 * np.sin(k * 0.01), "neck_pitch": -0.1}
        before = line.packets_in
        t0 = time.perf_counter()
        targets = gov.step(now, integrated=cmd, measured=state)
        backend.apply(targets, now)
        samples[k] = time.perf_counter() - t0
        if line.packets_in == before:
            raise RuntimeError("no goal packet reached the servo line")
        state = backend.read_state(now)
    sync_write_bytes = 14 + 5 * len(model.joints)
    transfer = backend.link.transfer_time(sync_write_bytes)
    return float(np.percentile(samples, 99) * 1e6), transfer * 1e6


def _run_sync(coro: Coroutine[Any, Any, None]) -> None:
    """Run a coroutine that never suspends (an actor hook on the in-process bus) to its end."""
    try:
        coro.send(None)
    except StopIteration:
        return
    coro.close()
    raise RuntimeError("the executer suspended: it cannot be driven synchronously")


def command_to_servo_executer_us(config: str | None = None, cycles: int = 2000) -> float:
    """p99 µs, real clock, through the executer ACTOR: from its step taking a head command
    (a gaze target) off its input stream to that cycle's sync-write packet reaching the
    simulated servo line (IK, safety governor, goal conversion, packet encoding and CRC, link)."""
    from eica_async import ActorContext, Bus, Category, ChannelCommand, ConfigPath, VirtualClock
    from transports.inproc import InProcTransport

    from .executer import RobovieExecuter, RobovieExecuterParams

    clock = VirtualClock()
    bus = Bus(InProcTransport(), "robovie")
    ctx = ActorContext("executer", "bench", "motion", clock, bus, np.random.default_rng(0),
                       lambda: None)
    params = (RobovieExecuterParams() if config is None  # a command-line path: as given
              else RobovieExecuterParams(model=ConfigPath(config)))
    ex = RobovieExecuter(ctx, params)
    _run_sync(ex.on_start())
    sim = ex.backend.line  # type: ignore[attr-defined]
    arrived: list[float] = []
    receive = sim.receive

    def timed_receive(data: bytes, t: float, t_first: float | None = None) -> Any:
        if len(data) > 7 and data[7] == Instruction.SYNC_WRITE and not arrived:
            arrived.append(time.perf_counter())
        return receive(data, t, t_first)

    sim.receive = timed_receive  # this bench's own servo line instance
    sim.hooked = True  # the native link calls ``receive`` above (it adds ~1 µs per packet)
    key = bus.key(Category.COMMAND, "head")
    period = 1.0 / 50.0
    samples = np.empty(cycles)
    for k in range(cycles):
        now = (k + 1) * period
        clock.advance_to(now)
        target = {"x": 1.0, "y": 0.3 * math.sin(k * 0.05), "z": 1.2 + 0.1 * math.cos(k * 0.03)}
        bus.publish(key, ChannelCommand("head", target, now, ("bench",)))
        arrived.clear()
        t0 = time.perf_counter()
        _run_sync(ex.step())
        if not arrived:
            raise RuntimeError("no goal packet reached the servo line")
        samples[k] = arrived[0] - t0
    return float(np.percentile(samples, 99) * 1e6)


def bench_servo_line(config: str | None = None) -> dict[str, float]:
    """The figures of ``eica bench servo-line --json``; ``command_to_servo_p99_us`` is measured
    through the executer actor, ``governor_to_servo_p99_us`` from the governor on."""
    model = RobovieModel.load() if config is None else RobovieModel.load(config)
    p99, transfer = command_to_servo_us(model)
    wall, cpu = _virtual_cycles(model, 5_000, 5)
    return {
        "virtual_cycles_per_s": wall,
        "virtual_cycles_per_cpu_s": cpu,
        "realtime_cpu_percent_200hz": realtime_cpu_percent(model),
        "command_to_servo_p99_us": command_to_servo_executer_us(config),
        "governor_to_servo_p99_us": p99,
        "link_transfer_us": transfer,
    }
