"""Cost per call of the gaze core's hot paths, for budgeting the controller, and the whole
swarm's speed (`bench_gaze`, for `eica bench gaze --json`).

`run()` returns a dict of figures (microseconds per call unless the key says otherwise);
the CLI wires it into `eica bench`. Benchmarks may read the wall clock; the logic never does.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from actors.gaze._arrays import FloatArray
from actors.gaze.control import BePolite, LookAtHuman, MutualAttention
from actors.gaze.gazefocus import gaze_focus
from actors.gaze.gazemap import GazeMap
from actors.gaze.headpose import fit_poses
from actors.gaze.headtracker import HeadTracker
from actors.gaze.motorplans import FollowGaze, PlanInputs
from actors.gaze.session import DEFAULT_CONFIG, with_scenario
from actors.gaze.speaking import SpectralSpeechDetector
from actors.scenario import Scenario, builtin_scenario
from eica_async import ComponentRegistry, Node, load_config, make_node
from eica_async import run as run_node
from eica_async.lowlevel import Handle, StepFn

_ANGLES = np.radians(np.arange(6) * 60.0)
LAYOUT: FloatArray = np.vstack(
    [
        np.stack([0.09 * np.cos(_ANGLES), 0.09 * np.sin(_ANGLES), np.full(6, 0.05)], axis=1),
        [[0.03, 0.0, 0.11], [-0.04, 0.02, 0.10]],
    ]
)


def _per_call_us(fn: Callable[[], object], calls: int, repeats: int = 5) -> float:
    """Best of `repeats` runs of `calls` calls, in microseconds per call (the machine is
    shared: the best run is the one least disturbed)."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, time.perf_counter() - t0)
    return best / calls * 1e6


def _random_rotations(rng: np.random.Generator, n: int) -> FloatArray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    flat = np.stack(
        [
            1 - 2 * (y * y + z * z),
            2 * (x * y - z * w),
            2 * (x * z + y * w),
            2 * (x * y + z * w),
            1 - 2 * (x * x + z * z),
            2 * (y * z - x * w),
            2 * (x * z - y * w),
            2 * (y * z + x * w),
            1 - 2 * (x * x + y * y),
        ],
        axis=1,
    )
    return flat.reshape(n, 3, 3)


def _markers(rng: np.random.Generator, n: int, noise: float) -> FloatArray:
    rots = _random_rotations(rng, n)
    pos = rng.normal(size=(n, 3))
    obs: FloatArray = (
        np.einsum("fij,nj->fni", rots, LAYOUT)
        + pos[:, None]
        + rng.normal(scale=noise, size=(n, LAYOUT.shape[0], 3))
    )
    return obs


def bench_headfit(frames: int = 100_000, seed: int = 0) -> dict[str, float]:
    """Head fit: one frame through the tracker (clean, and with one outlier marker), and a
    batch of `frames` frames with 10% of markers missing."""
    rng = np.random.default_rng(seed)
    obs = _markers(rng, frames, 0.001)
    valid = rng.random(obs.shape[:2]) > 0.1
    tracker = HeadTracker(LAYOUT)
    one, mask = obs[0], valid[0]
    bad = one.copy()
    bad[2] += 0.1
    t0 = time.perf_counter()
    fits = fit_poses(LAYOUT, obs, valid)
    cold_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    fit_poses(LAYOUT, obs, valid)
    warm_s = time.perf_counter() - t0
    block = 46  # 0.1 s of a 460 Hz marker stream
    block_us = _per_call_us(lambda: fit_poses(LAYOUT, obs[:block], valid[:block]), 200)
    return {
        "headfit_single_us": _per_call_us(lambda: tracker.update(one, mask, 0.0), 2000),
        "headfit_single_outlier_us": _per_call_us(lambda: tracker.update(bad, mask, 0.0), 300),
        "headfit_batch_frames": float(frames),
        "headfit_batch_cold_s": cold_s,
        "headfit_batch_warm_s": warm_s,
        "headfit_batch_us_per_frame": warm_s / frames * 1e6,
        "headfit_block46_us_per_frame": block_us / block,
        "headfit_batch_ok_fraction": float(fits.ok.mean()),
    }


def bench_gazemap(components: int = 8, seed: int = 0) -> dict[str, float]:
    """Gaze-map step: during a fixation (the mixture test and an update over `components`
    components), during saccades, and with no focus."""
    rng = np.random.default_rng(seed)
    gm = GazeMap()
    places = rng.uniform(-1.0, 1.0, size=(components, 3))
    t = 0.0
    for place in places:  # build the map: one fixation on each place
        for _ in range(gm.params.nu + 4):
            gm.step(place, t)
            t += 0.05
    fix = places[-1].copy()
    jumps = [places[k % components] for k in range(4096)]
    it = iter(jumps * 10)
    return {
        "gazemap_components": float(len(gm)),
        "gazemap_step_fixation_us": _per_call_us(lambda: gm.step(fix, t), 5000),
        "gazemap_step_saccade_us": _per_call_us(lambda: gm.step(next(it), t), 5000),
        "gazemap_step_no_focus_us": _per_call_us(lambda: gm.step(None, t), 20000),
    }


def bench_others(seed: int = 0) -> dict[str, float]:
    """Gaze focus, a 20 ms audio block through the spectral VAD, the three control steps and
    a motor-plan step."""
    rng = np.random.default_rng(seed)
    head, ray = np.array([1.0, 0.0, 1.4]), np.array([-1.0, 0.1, -0.5])
    scene = rng.uniform(0.0, 1.0, size=(7, 3))
    vad = SpectralSpeechDetector()
    block = 0.01 * rng.normal(size=320)
    lah, bp, ma = LookAtHuman(), BePolite(), MutualAttention()
    fg, inputs = FollowGaze(), PlanInputs(gaze_focus=(0.5, 0.0, 0.8))
    clock = iter(np.arange(0.0, 1e6, 0.02).tolist())

    def control() -> None:
        now = next(clock)
        lah.step(now, max_weight=0.0, speaking_duration=5.0, angle=0.1, confirming=False)
        bp.step(now, robot_looking_at_human=True, angle=0.1, confirming=False)
        ma.step(now, strongest=1, most_recent=1, speaking_duration=5.0, confirming=True)

    return {
        "gaze_focus_us": _per_call_us(lambda: gaze_focus(head, ray, scene), 3000),
        "spectral_vad_20ms_block_us": _per_call_us(lambda: vad.update(block, 0.0), 3000),
        "control_three_steps_us": _per_call_us(control, 5000),
        "motorplan_step_us": _per_call_us(lambda: fg.step(0.0, inputs), 5000),
    }


def run(frames: int = 100_000, seed: int = 0) -> dict[str, float]:
    """All figures in one dict."""
    return {**bench_headfit(frames, seed), **bench_gazemap(seed=seed), **bench_others(seed)}


# --- the whole swarm ----------------------------------------------------------------------


def _swarm_node(scenario: Scenario, *, virtual: bool) -> Node:
    """The node of ``configs/gaze.toml`` playing ``scenario`` (what ``run_scenario`` builds)."""
    registry = ComponentRegistry.with_plugins()
    config = with_scenario(load_config(DEFAULT_CONFIG, registry), scenario, 0.0, 0)
    return make_node(config, virtual=virtual, registry=registry)


def _timing(acc: dict[str, float], cnt: dict[str, int]) -> Callable[[StepFn], StepFn]:
    def wrap(step: StepFn) -> StepFn:
        async def timed(h: Handle) -> None:
            t0 = time.perf_counter()
            await step(h)
            name = h.spec.name
            acc[name] = acc.get(name, 0.0) + time.perf_counter() - t0
            cnt[name] = cnt.get(name, 0) + 1

        return timed

    return wrap


def _runtime_only(acc: dict[str, int]) -> Callable[[StepFn], StepFn]:
    """Steps that count themselves and do no work, but Setup's (which creates the others):
    what the scheduler, supervision and clock cost for the same actors at the same rates."""
    def wrap(step: StepFn) -> StepFn:
        async def counted(h: Handle) -> None:
            acc[h.spec.name] = acc.get(h.spec.name, 0) + 1
            if h.spec.name == "setup":
                await step(h)

        return counted

    return wrap


def _best_virtual_s(scene: Scenario, duration_s: float, repeats: int,
                    wrap: Callable[[StepFn], StepFn] | None = None) -> tuple[float, float]:
    """Best wall and best CPU seconds of ``repeats`` virtual runs of ``duration_s``."""
    best_wall, best_cpu = math.inf, math.inf
    for _ in range(repeats):
        node = _swarm_node(scene, virtual=True)
        if wrap is not None:
            node.scheduler.wrap_step(wrap)
        wall0, cpu0 = time.perf_counter(), time.process_time()
        run_node(node.run, duration_s)
        best_wall = min(best_wall, time.perf_counter() - wall0)
        best_cpu = min(best_cpu, time.process_time() - cpu0)
    return best_wall, best_cpu


def bench_gaze(duration_s: float = 60.0, realtime_s: float = 10.0, scenario: int = 1,
               repeats: int = 3) -> dict[str, Any]:
    """The whole gaze swarm (every actor, the integrator, the executer and its servo line)
    driven by the 460 Hz marker stream of builtin scenario ``scenario``, in one process.

    - ``robot_s_per_wall_s``: virtual seconds per wall second of a ``duration_s`` run, best
      of ``repeats`` (timeit's rule: the least disturbed run on a shared machine);
      ``robot_s_per_cpu_s`` the same per CPU second of this process.
    - ``per_actor_ms_per_robot_s``: wall ms each actor's steps took per virtual second (one
      more run, its steps timed; a step's time includes the handlers its publishes call).
    - ``realtime_cpu_percent``: the same swarm live (real clock) for ``realtime_s``: CPU
      seconds over wall seconds, in % of one core.
    - ``runtime_only_robot_s_per_wall_s``: the same actors at the same rates with their
      steps' work removed (Setup's kept), best of ``repeats``: the ceiling the runtime's
      scheduling, supervision and clock leave for any actors at these rates;
      ``runtime_only_steps_per_robot_s`` the steps that run took per virtual second, the
      same as the full swarm's ``steps_per_robot_s`` (its timed run's).
    """
    scene = builtin_scenario(scenario - 1)
    run_node(_swarm_node(scene, virtual=True).run, 2.0)  # warm caches and imports
    best_wall, best_cpu = _best_virtual_s(scene, duration_s, repeats)
    steps: dict[str, int] = {}
    floor_wall, _ = _best_virtual_s(scene, duration_s, repeats, _runtime_only(steps))
    acc: dict[str, float] = {}
    cnt: dict[str, int] = {}
    node = _swarm_node(scene, virtual=True)
    node.scheduler.wrap_step(_timing(acc, cnt))
    run_node(node.run, duration_s)
    per_actor = {name: 1000.0 * t / duration_s
                 for name, t in sorted(acc.items(), key=lambda kv: -kv[1])}
    live = _swarm_node(scene, virtual=False)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    run_node(live.run, realtime_s)
    live_wall, live_cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return {
        "robot_s_per_wall_s": duration_s / best_wall,
        "realtime_cpu_percent": 100.0 * live_cpu / live_wall,
        "robot_s_per_cpu_s": duration_s / best_cpu,
        "robot_s": duration_s,
        "runtime_only_robot_s_per_wall_s": duration_s / floor_wall,
        "steps_per_robot_s": sum(cnt.values()) / duration_s,
        "runtime_only_steps_per_robot_s": sum(steps.values()) / (repeats * duration_s),
        "per_actor_ms_per_robot_s": per_actor,
        "per_actor_us_per_step": {name: 1e6 * acc[name] / cnt[name] for name in per_actor},
    }
