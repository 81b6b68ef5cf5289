"""The synthetic explainer: a person explaining the machine to the robot, step by step.

Two phases. `_plan` walks the script once, event by event (a few hundred events): utterances
and pauses, where the head turns and when, where the index finger goes, the confirmations.
`_render` turns the plan into per-frame arrays with numpy in one pass (minimum-jerk tracks,
sway, marker layouts, noise, dropouts) and synthesises the sound.

The gaze pattern follows the speaker's figures in the spec's human-human section: an
utterance begins with the explainer looking away, at the part he explains (Kendon 1967), and
tends to end with a look at the listener that lasts into the pause; whether an utterance ends
with a look is drawn with a probability steered so that the planned time looking at the
listener stays near `gaze.listener_fraction` (Argyle's ~41% for speakers), with looks of
`gaze.look_mean_s` on average (a look is drawn when the plan is behind the target).
Each step ends with a confirmation: a look at the listener, a
confirming annotation and a small nod.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from actors.scenario.errors import ScenarioError
from actors.scenario.model import (
    F64,
    HEAD_MARKERS,
    MARKER_NAMES,
    OBJECT_NAMES,
    PART_MARKERS,
    HeadTruth,
    Scenario,
    Scene,
    intervals_array,
)
from actors.scenario.motion import (
    direction_from,
    look_frames,
    sequential_starts,
    sway,
    track,
    unit,
    yaw_pitch,
)
from actors.scenario.params import (
    BuiltinSpec,
    GazeParams,
    GeneratorParams,
    ScenarioConfig,
    as_dict,
    load_config,
)
from actors.scenario.speech import synthesise
from eica_async import get_logger

log = get_logger(__name__)

GENERATOR_VERSION = "1"
ACTIONS = ("press", "turn", "read")
TARGETS = ("listener", *OBJECT_NAMES, "away")
FORWARD = np.array([-1.0, 0.0, 0.0])  # the explainer faces the robot (-x) ...
LEFT = np.array([0.0, -1.0, 0.0])  # ... so his left is -y


@dataclass(frozen=True, slots=True)
class Step:
    action: str  # press | turn | read
    part: str

    @staticmethod
    def parse(text: str) -> Step:
        words = text.split()
        if len(words) != 2 or words[0] not in ACTIONS or words[1] not in OBJECT_NAMES:
            raise ScenarioError(
                f"bad script step {text!r}: expected '<{'|'.join(ACTIONS)}> <part>' with part "
                f"one of {', '.join(OBJECT_NAMES)}"
            )
        return Step(words[0], words[1])


@dataclass(frozen=True, slots=True)
class Explainer:
    """One explainer's own traits, drawn once per scenario (a scenario's truth, in its meta)."""

    eye_only_range_deg: float  # a target this close to the head's line is reached by the eyes
    head_slope: float  # the head's share of a shift beyond the eye-only range
    band_rotation: F64  # (3, 3) the headband's frame in the head's
    band_shift: F64  # (3,) m, the band's origin in the head frame

    def as_meta(self) -> dict[str, object]:
        yaw, pitch, roll = _euler_deg(self.band_rotation)
        return {"eye_only_range_deg": self.eye_only_range_deg, "head_slope": self.head_slope,
                "band_yaw_pitch_roll_deg": [yaw, pitch, roll],
                "band_shift_m": self.band_shift.tolist()}


def draw_explainer(p: GeneratorParams, rng: np.random.Generator) -> Explainer:
    """The explainer's eye-head traits and headband placement (docs/decisions/0100, 0103)."""
    e, hb = p.eye_head, p.headband
    eor = float(rng.uniform(e.eye_only_range_deg[0], e.eye_only_range_deg[1]))
    slope = float(rng.uniform(e.head_slope[0], e.head_slope[1]))
    tilt = np.radians(rng.uniform(-hb.tilt_deg, hb.tilt_deg, 3))
    shift = rng.uniform(-hb.shift_m, hb.shift_m, 3)
    return Explainer(eor, slope, _rotation(*tilt), np.asarray(shift, dtype=np.float64))


def _rotation(yaw: float, pitch: float, roll: float) -> F64:
    """Rz(yaw) Ry(-pitch) Rx(roll): x forward, y left, z up; positive pitch looks up."""
    cy, sy, cp, sp, cr, sr = (np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch),
                              np.cos(roll), np.sin(roll))
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return np.asarray(rz @ ry @ rx, dtype=np.float64)


def _euler_deg(r: F64) -> tuple[float, float, float]:
    yaw = float(np.degrees(np.arctan2(r[1, 0], r[0, 0])))
    pitch = float(np.degrees(np.arcsin(np.clip(r[2, 0], -1.0, 1.0))))
    roll = float(np.degrees(np.arctan2(r[2, 1], r[2, 2])))
    return yaw, pitch, roll


@dataclass(slots=True)
class _Plan:
    """Keyframes and intervals, in time order per list."""

    gaze: list[tuple[float, int, F64]] = field(default_factory=list)  # t, target, point
    finger: list[tuple[float, float, F64]] = field(default_factory=list)  # t, duration, tip
    roll: list[tuple[float, float, float]] = field(default_factory=list)  # t, duration, rad
    utterances: list[tuple[float, float]] = field(default_factory=list)
    confirming: list[tuple[float, float]] = field(default_factory=list)
    listener_s: float = 0.0  # planned time looking at the listener


def generate(
    seed: int,
    duration_s: float,
    script: tuple[str, ...] | list[str] = ("press button_1", "turn knob", "read lcd"),
    params: GeneratorParams | None = None,
    name: str | None = None,
) -> Scenario:
    """A synthetic scenario of `duration_s` seconds explaining `script`, fully seeded."""
    if duration_s <= 0:
        raise ScenarioError(f"duration_s must be positive, got {duration_s}")
    p = params if params is not None else load_config().generator
    steps = [Step.parse(s) for s in script]
    if not steps:
        raise ScenarioError("a script needs at least one step")
    rng = np.random.default_rng(seed)
    # The realistic explainer's draws come from a stream of their own, so that with its
    # features off a seed still makes, bit for bit, the scenario it always made.
    extra = np.random.default_rng([seed, 0xE7E5])
    who = draw_explainer(p, extra)
    scene = make_scene(p)
    plan = _plan(steps, duration_s, p, scene, rng, extra)
    scenario = _render(plan, duration_s, p, scene, rng, name or f"seed-{seed}", who, extra)
    meta = {
        "generator": "actors.scenario.generator",
        "generator_version": GENERATOR_VERSION,
        "seed": seed,
        "duration_s": duration_s,
        "script": list(script),
        "params": as_dict(p),
        "explainer": who.as_meta(),
    }
    log.debug("scenario generated", name=scenario.name, frames=scenario.n_frames)
    return dataclasses.replace(scenario, meta=meta)


def builtin_scenarios(config: ScenarioConfig | None = None) -> list[Scenario]:
    """The six built-in scenarios of `configs/scenario.toml` (different scripts and seeds)."""
    cfg = config if config is not None else load_config()
    return [builtin_scenario(k, cfg) for k in range(len(cfg.builtin))]


def builtin_scenario(k: int, config: ScenarioConfig | None = None) -> Scenario:
    """Built-in scenario k (0-based)."""
    cfg = config if config is not None else load_config()
    if not 0 <= k < len(cfg.builtin):
        raise ScenarioError(f"built-in scenario {k} does not exist (0..{len(cfg.builtin) - 1})")
    spec: BuiltinSpec = cfg.builtin[k]
    return generate(spec.seed, spec.duration_s, spec.steps, cfg.generator, spec.name)


def random_script(rng: np.random.Generator, n_steps: int) -> tuple[str, ...]:
    """A script of n_steps covering every part once before any repeats (as an explanation)."""
    parts = list(rng.permutation(OBJECT_NAMES))
    while len(parts) < n_steps:
        parts.append(str(rng.choice(OBJECT_NAMES)))
    return tuple(f"{_action_for(str(part))} {part}" for part in parts[:n_steps])


def generate_from_seeds(
    seeds: list[int] | tuple[int, ...], config: ScenarioConfig | None = None
) -> list[Scenario]:
    """One scenario per seed, of the built-ins' kind: script and duration drawn from the seed."""
    cfg = config if config is not None else load_config()
    return [generate_for_seed(seed, None, cfg) for seed in seeds]


def generate_for_seed(
    seed: int, duration_s: float | None = None, config: ScenarioConfig | None = None
) -> Scenario:
    """A scenario whose script (and, unless given, duration) is drawn from the seed."""
    cfg = config if config is not None else load_config()
    rs = cfg.random_script
    rng = np.random.default_rng([seed, 0x5C21])  # the script's stream, apart from the motion's
    n = int(rng.integers(rs.steps[0], rs.steps[1] + 1))
    drawn = float(np.round(rng.uniform(rs.duration_s[0], rs.duration_s[1]), 1))
    duration = drawn if duration_s is None else duration_s
    return generate(seed, duration, random_script(rng, n), cfg.generator, f"seed-{seed}")


def make_scene(p: GeneratorParams) -> Scene:
    """The scene of the configuration: parts, robot pose and face, head marker layout."""
    yaw = np.radians(p.scene.robot_yaw_deg)
    c, s = np.cos(yaw), np.sin(yaw)
    return Scene(
        parts={k: np.asarray(v, dtype=np.float64) for k, v in p.scene.parts.items()},
        robot_position=np.asarray(p.scene.robot_position, dtype=np.float64),
        robot_rotation=np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
        robot_face=np.asarray(p.scene.robot_face, dtype=np.float64),
        head_layout=np.asarray(p.scene.head_layout, dtype=np.float64),
    )


def _action_for(part: str) -> str:
    return "read" if part == "lcd" else "turn" if part == "knob" else "press"


def _gamma(rng: np.random.Generator, mean: float, sd: float, minimum: float) -> float:
    shape = (mean / sd) ** 2
    return max(minimum, float(rng.gamma(shape, mean / shape)))


# ---------------------------------------------------------------- planning (event by event)


def _plan(
    steps: list[Step], duration_s: float, p: GeneratorParams, scene: Scene,
    rng: np.random.Generator, extra: np.random.Generator,
) -> _Plan:
    plan = _Plan()
    head = np.asarray(p.body.head_position)
    rest = _rest_tip(p, side=-1.0)
    plan.gaze.append((0.0, 0, scene.robot_face))
    plan.finger.append((0.0, 0.0, rest))
    t = p.speech.lead_in_s
    plan.listener_s = t
    k = 0
    while t < duration_s:
        step = steps[k % len(steps)]
        k += 1
        n_utt = int(rng.integers(p.speech.utterances_per_step[0],
                                 p.speech.utterances_per_step[1] + 1))
        for u in range(n_utt):
            t = _plan_utterance(plan, step, t, u == n_utt - 1, p, scene, head, rest, rng,
                                extra)
            if t >= duration_s:
                break
    if p.dwell.glance_probability > 0.0:
        _add_glances(plan, p, scene, extra)
    return plan


def _plan_utterance(
    plan: _Plan, step: Step, s: float, last: bool, p: GeneratorParams,
    scene: Scene, head: F64, rest: F64, rng: np.random.Generator, extra: np.random.Generator,
) -> float:
    """Plan one utterance starting at s and the pause after it; returns the next start."""
    g, sp = p.gaze, p.speech
    e = s + _gamma(rng, sp.utterance_mean_s, sp.utterance_sd_s, sp.utterance_min_s)
    pause = _gamma(rng, sp.pause_mean_s, sp.pause_sd_s, sp.pause_min_s)
    plan.utterances.append((s, e))
    part = scene.parts[step.part]
    # Kendon: the utterance begins looking away, mostly at the part being explained.
    if rng.random() < g.part_probability:
        plan.gaze.append((s - g.away_lead_s, TARGETS.index(step.part), part))
    else:
        plan.gaze.append((s - g.away_lead_s, TARGETS.index("away"), _near(part, head, g, rng)))
    pointing = rng.random() < p.pointing.probability
    if pointing:
        onset = s + p.pointing.start_delay_s
        if p.pointing.onset_sd_s > 0.0:
            # The hand leads or lags the eyes (docs/decisions/0102), never before the
            # utterance's look away begins.
            onset = max(s - g.away_lead_s, onset + float(extra.normal(0.0, p.pointing.onset_sd_s)))
        _plan_pointing(plan, step, onset, part, p)
    if last:
        c0 = e - p.confirm.lead_s
        c1 = c0 + float(rng.uniform(p.confirm.duration_s[0], p.confirm.duration_s[1]))
        plan.confirming.append((c0, c1))
        pause = max(pause, c1 - e + sp.pause_min_s) + sp.step_pause_s
    nxt = e + pause
    # The chance of a look is what keeps the planned look time on target by the next
    # utterance: behind, he looks; ahead, he keeps his eyes on the machine.
    needed = g.listener_fraction * nxt - plan.listener_s
    look = last or rng.random() < np.clip(needed / g.look_mean_s, 0.0, 1.0)
    hand_down = e + p.pointing.retract_delay_s
    if look:
        length = _gamma(rng, g.look_mean_s, g.look_sd_s, g.look_min_s)
        end = nxt - g.away_lead_s
        # He ends looking at the listener; before a confirmation, already there when it starts.
        latest = e - p.confirm.lead_s - 0.8 if last else e - 0.3
        start = max(s + g.min_away_s, min(end - length, latest))
        if start < end:
            plan.gaze.append((start, 0, scene.robot_face))
            # Count the look as the head will be on the face: less about a turn's time.
            plan.listener_s += max(end - start - g.turn_base_s, 0.0)
            hand_down = start + p.pointing.retract_delay_s
    if pointing:
        plan.finger.append((max(hand_down, e - 0.5), p.pointing.reach_s, rest))
    return nxt


def _plan_pointing(plan: _Plan, step: Step, t: float, part: F64, p: GeneratorParams) -> None:
    pt = p.pointing
    up = np.array([0.0, 0.0, 1.0])
    hover = part + up * pt.hover_m
    plan.finger.append((t, pt.reach_s, hover))
    if step.action == "press":
        plan.finger.append((t + pt.reach_s + 0.3, 0.2, part + up * pt.press_m))
        plan.finger.append((t + pt.reach_s + 0.55, 0.2, hover))
    elif step.action == "turn":
        plan.finger.append((t + pt.reach_s, 0.2, part + up * pt.press_m))
        plan.roll.append((t + pt.reach_s + 0.2, 0.8, np.radians(pt.knob_turn_deg)))
        plan.roll.append((t + pt.reach_s + 1.1, 0.5, 0.0))


def _add_glances(plan: _Plan, p: GeneratorParams, scene: Scene,
                 rng: np.random.Generator) -> None:
    """Break some looks at a part with a glance at another part and back (docs/decisions/0101):
    dwell times vary, and some shifts are small enough for the eyes alone."""
    d = p.dwell
    keys = plan.gaze
    out: list[tuple[float, int, F64]] = []
    for k, (t0, target, point) in enumerate(keys):
        out.append((t0, target, point))
        name = TARGETS[target]
        if name not in OBJECT_NAMES or k + 1 >= len(keys) or rng.random() >= d.glance_probability:
            continue
        span = keys[k + 1][0] - t0
        glance = _gamma(rng, d.glance_mean_s, d.glance_sd_s, d.glance_min_s)
        room = span - glance - 2.0 * d.glance_min_s
        if room <= 0.0:
            continue
        start = t0 + d.glance_min_s + float(rng.uniform(0.0, room))
        other = str(rng.choice([o for o in OBJECT_NAMES if o != name]))
        out.append((start, TARGETS.index(other), scene.parts[other]))
        out.append((start + glance, target, point))
    plan.gaze = out


def _near(part: F64, head: F64, g: GazeParams, rng: np.random.Generator) -> F64:
    """A "thinking" glance: a point about away_offset_deg from the part, seen from the head."""
    dist = float(np.linalg.norm(part - head))
    spread = dist * np.tan(np.radians(g.away_offset_deg))
    return np.asarray(part + rng.normal(0.0, spread, 3), dtype=np.float64)


def _rest_tip(p: GeneratorParams, side: float) -> F64:
    """The index tip with the arm hanging; side +1 is the explainer's left, -1 his right."""
    down = np.array([0.0, 0.0, p.body.rest_hand_down_m])
    return np.asarray(_shoulder(p, side) + FORWARD * p.body.rest_hand_forward_m - down)


def _shoulder(p: GeneratorParams, side: float) -> F64:
    head = np.asarray(p.body.head_position)
    return np.asarray(
        head
        + side * LEFT * p.body.shoulder_half_width_m
        - np.array([0.0, 0.0, p.body.shoulder_drop_m]),
        dtype=np.float64,
    )


# ---------------------------------------------------------------- rendering (vectorised)


def _render(
    plan: _Plan, duration_s: float, p: GeneratorParams, scene: Scene,
    rng: np.random.Generator, name: str, who: Explainer, extra: np.random.Generator,
) -> Scenario:
    n = round(duration_s * p.capture.rate_hz)
    t = np.arange(n, dtype=np.float64) / p.capture.rate_hz
    utterances = _clip_intervals(plan.utterances, duration_s)
    confirming = _clip_intervals(plan.confirming, duration_s)
    body_sway = sway(t, rng, p.body.sway_m, p.body.sway_hz, 3)
    head_pos = np.asarray(p.body.head_position) + body_sway
    rotation, target, gaze = _head(plan, t, confirming, p, rng, who)
    positions = np.empty((n, len(MARKER_NAMES), 3))
    layout = scene.head_layout
    if p.headband.tilt_deg > 0.0 or p.headband.shift_m > 0.0:
        # the band sits off the head's axes; the scene keeps the nominal layout (what a
        # user would measure on the band), so a fit of it sees the band's frame
        layout = who.band_shift + scene.head_layout @ who.band_rotation.T
    positions[:, : len(HEAD_MARKERS)] = head_pos[:, None, :] + np.einsum(
        "fij,kj->fki", rotation, layout
    )
    right_tip = _finger_track(plan, t) + body_sway
    right = _hand_markers(right_tip, _shoulder(p, -1.0) + body_sway, _roll_track(plan, t), p)
    left_tip = _rest_tip(p, +1.0) + body_sway + sway(t, rng, 0.01, p.body.sway_hz, 3)
    left = _hand_markers(left_tip, _shoulder(p, +1.0) + body_sway, np.zeros(n), p)
    for side, markers in (("l", left), ("r", right)):
        for label, xyz in markers.items():
            positions[:, MARKER_NAMES.index(f"{side}_{label}")] = xyz
    for part in PART_MARKERS:
        positions[:, MARKER_NAMES.index(part)] = scene.parts[part]
    del left, right
    _add_marker_noise(positions, p.capture.marker_noise_m, rng)
    valid = _validity(positions, right_tip, scene, p, rng)
    if p.capture.burst_rate_hz > 0.0:
        valid &= _bursts(n, p, extra)
    positions[~valid] = np.nan
    stored = positions.astype(np.float32)
    # the float64 frames go before the sound is made, whose temporaries then reuse their
    # memory: a build's peak is what a worker faults in (docs/decisions/0177)
    del positions
    sound = synthesise(utterances, duration_s, p.sound, rng)
    return Scenario(
        name=name,
        rate_hz=p.capture.rate_hz,
        positions=stored,
        valid=valid,
        sound=sound,
        confirming=confirming,
        utterances=utterances,
        scene=scene,
        truth=HeadTruth(
            position=head_pos.astype(np.float32),
            rotation=rotation.astype(np.float32),
            target=target,
            target_names=TARGETS,
            gaze=None if gaze is None else gaze.astype(np.float32),
        ),
    )


#: frames of marker noise drawn at a time
NOISE_BLOCK = 4096


def _add_marker_noise(positions: F64, sd: float, rng: np.random.Generator) -> None:
    """Add float32 N(0, sd) noise to every coordinate of the (T, M, 3) `positions`, in place.

    Drawn a block of frames at a time: the generator yields the same stream of draws as one
    draw of the whole shape, without two more arrays of that size."""
    for i in range(0, len(positions), NOISE_BLOCK):
        frames = positions[i: i + NOISE_BLOCK]
        jitter = rng.standard_normal(frames.shape, dtype=np.float32)
        jitter *= sd
        frames += jitter


def _clip_intervals(pairs: list[tuple[float, float]], duration_s: float) -> F64:
    arr = np.clip(np.asarray(pairs, dtype=np.float64).reshape(-1, 2), 0.0, duration_s)
    return intervals_array(arr[arr[:, 1] > arr[:, 0]])


def _head(
    plan: _Plan, t: F64, confirming: F64, p: GeneratorParams, rng: np.random.Generator,
    who: Explainer,
) -> tuple[F64, np.ndarray, F64 | None]:
    """Head rotations (T, 3, 3), the attended target per frame (T,) int8 and, with eye-head
    coordination on, the eyes' lines of sight (T, 3) (None: the head points at the target)."""
    g = p.gaze
    head = np.asarray(p.body.head_position)
    times = np.array([k[0] for k in plan.gaze])
    points = np.stack([k[2] for k in plan.gaze])
    angles = yaw_pitch(points - head, FORWARD, LEFT)
    targets = np.array([key[1] for key in plan.gaze], dtype=np.int8)
    if p.eye_head.enabled:
        return _eyes_and_head(t, times, angles, targets, confirming, p, rng, who)
    amplitude = np.degrees(np.linalg.norm(np.diff(angles, axis=0, prepend=angles[:1]), axis=1))
    durations = g.turn_base_s + g.turn_per_deg_s * amplitude
    starts = sequential_starts(times, durations)
    yp = track(t, starts, durations, angles, angles[0])
    yp[:, 1] += _nods(t, confirming, p)
    wobble = sway(t, rng, np.radians(p.body.sway_deg), p.body.sway_hz, 3)
    yp += wobble[:, :2]
    rotation = look_frames(direction_from(yp, FORWARD, LEFT), wobble[:, 2])
    k = np.maximum(np.searchsorted(starts, t, side="right") - 1, 0)
    return rotation, targets[k], None


def head_keys(gaze: F64, eye_only_range: float, slope: float, eye_range: float) -> F64:
    """(K, 2) head yaw/pitch (rad) at the end of each gaze shift to gaze[k] (K, 2).

    The eye-head model of docs/decisions/0100: a target within `eye_only_range` of where the
    head points is reached by the eyes alone; beyond it the head turns `slope` times the
    excess, toward the target; the eyes then never sit farther than `eye_range` in the head.
    The head starts where the first target is (the explainer faces what he first looks at).
    """
    out = np.empty_like(gaze)
    h = gaze[0].copy()
    out[0] = h
    for k in range(1, len(gaze)):
        e = gaze[k] - h
        size = float(np.hypot(e[0], e[1]))
        if size > eye_only_range:
            h = h + e * (slope * (size - eye_only_range) / size)
        eye = gaze[k] - h
        ecc = float(np.hypot(eye[0], eye[1]))
        if ecc > eye_range:
            h = gaze[k] - eye * (eye_range / ecc)
        out[k] = h
    return out


def _eyes_and_head(
    t: F64, times: F64, gaze_keys: F64, targets: np.ndarray, confirming: F64,
    p: GeneratorParams, rng: np.random.Generator, who: Explainer,
) -> tuple[F64, np.ndarray, F64]:
    """The eyes jump to each target along the saccades' main sequence; the head follows a
    little later along the head's, covering only its share (`head_keys`); the eyes hold the
    target while the head moves, nods and wobbles (the vestibulo-ocular reflex), as far as
    their range allows."""
    e, g = p.eye_head, p.gaze
    amp = np.degrees(np.linalg.norm(np.diff(gaze_keys, axis=0, prepend=gaze_keys[:1]), axis=1))
    g_dur = e.saccade_base_s + e.saccade_per_deg_s * amp
    g_starts = sequential_starts(times, g_dur)
    gaze = track(t, g_starts, g_dur, gaze_keys, gaze_keys[0])
    heads = head_keys(gaze_keys, np.radians(who.eye_only_range_deg), who.head_slope,
                      np.radians(e.eye_range_deg))
    h_amp = np.degrees(np.linalg.norm(np.diff(heads, axis=0, prepend=heads[:1]), axis=1))
    h_dur = g.turn_base_s + g.turn_per_deg_s * h_amp
    h_starts = sequential_starts(g_starts + e.head_delay_s, h_dur)
    yp = track(t, h_starts, h_dur, heads, heads[0])
    yp[:, 1] += _nods(t, confirming, p)
    wobble = sway(t, rng, np.radians(p.body.sway_deg), p.body.sway_hz, 3)
    yp += wobble[:, :2]
    eye = gaze - yp
    ecc = np.hypot(eye[:, 0], eye[:, 1])
    limit = np.radians(e.eye_range_deg)
    over = ecc > limit
    eye[over] *= (limit / ecc[over])[:, None]
    rotation = look_frames(direction_from(yp, FORWARD, LEFT), wobble[:, 2])
    lines = direction_from(yp + eye, FORWARD, LEFT)
    k = np.maximum(np.searchsorted(g_starts, t, side="right") - 1, 0)
    return rotation, targets[k], lines


def _nods(t: F64, confirming: F64, p: GeneratorParams) -> F64:
    """Pitch offsets (rad): `nods` small downward nods at the start of each confirmation."""
    c = p.confirm
    out = np.zeros_like(t)
    span = c.nods / c.nod_freq_hz
    for c0, _c1 in confirming:
        i0, i1 = np.searchsorted(t, [c0, c0 + span])
        tau = t[i0:i1] - c0
        depth = np.radians(c.nod_amplitude_deg)
        out[i0:i1] = -depth * 0.5 * (1 - np.cos(2 * np.pi * c.nod_freq_hz * tau))
    return out


def _finger_track(plan: _Plan, t: F64) -> F64:
    keys = sorted(plan.finger, key=lambda k: k[0])
    times = np.array([k[0] for k in keys])
    durations = np.array([k[1] for k in keys])
    values = np.stack([k[2] for k in keys])
    return track(t, sequential_starts(times, durations), durations, values, values[0])


def _roll_track(plan: _Plan, t: F64) -> F64:
    if not plan.roll:
        return np.zeros_like(t)
    times = np.array([k[0] for k in plan.roll])
    durations = np.array([k[1] for k in plan.roll])
    values = np.array([[k[2]] for k in plan.roll])
    return track(t, sequential_starts(times, durations), durations, values, np.zeros(1))[:, 0]


def _hand_markers(tip: F64, shoulder: F64, roll: F64, p: GeneratorParams) -> dict[str, F64]:
    """Wrist ring, palm sides and index tip for a hand whose index tip is at `tip`.

    The hand lies along the line from the shoulder to the tip (a straight, pointing arm);
    the palm's normal is horizontal-ish (hand direction x the body's left), rolled by `roll`.
    """
    b = p.body
    along = unit(tip - shoulder)
    n0 = unit(np.cross(along, LEFT))
    m0 = np.cross(along, n0)
    c, s = np.cos(roll)[:, None], np.sin(roll)[:, None]
    normal, side = c * n0 + s * m0, -s * n0 + c * m0
    wrist = tip - along * b.finger_length_m
    palm = wrist + along * b.palm_offset_m
    out = {
        "index": tip,
        "palm_a": palm + normal * b.palm_half_thickness_m,
        "palm_b": palm - normal * b.palm_half_thickness_m,
    }
    for i in range(4):
        a = i * np.pi / 2
        out[f"wrist_{i + 1}"] = wrist + b.wrist_radius_m * (np.cos(a) * normal + np.sin(a) * side)
    return out


def _bursts(n: int, p: GeneratorParams, rng: np.random.Generator) -> np.ndarray:
    """(T, 28) validity of burst drop-outs (docs/decisions/0104): a burst hides several
    markers of one body part at once (the head's band, one hand) for a while, and may come
    back as a few drop-outs in a row (a flickering marker); the parts' markers are fixed and
    seen from above, so they are left to the occlusions of `_validity`."""
    cap = p.capture
    valid = np.ones((n, len(MARKER_NAMES)), dtype=np.bool_)
    groups = [list(range(len(HEAD_MARKERS))),
              [MARKER_NAMES.index(m) for m in MARKER_NAMES if m.startswith("l_")],
              [MARKER_NAMES.index(m) for m in MARKER_NAMES if m.startswith("r_")]]
    for members in groups:
        count = int(rng.poisson(cap.burst_rate_hz * n / cap.rate_hz))
        for start in rng.integers(0, n, size=count):
            hidden = [m for m in members if rng.random() < cap.burst_fraction]
            if not hidden:
                hidden = [members[int(rng.integers(len(members)))]]
            f = int(start)
            for _ in range(int(rng.integers(1, cap.burst_repeat + 1))):
                length = int(np.ceil(rng.exponential(cap.burst_mean_s * cap.rate_hz)))
                valid[f: f + length, hidden] = False
                f += length + int(np.ceil(rng.exponential(cap.burst_mean_s * cap.rate_hz)))
                if f >= n:
                    break
    return valid


def _validity(
    positions: F64, right_tip: F64, scene: Scene, p: GeneratorParams, rng: np.random.Generator
) -> np.ndarray:
    """(T, 28) validity: random occlusion episodes, and parts hidden under the pointing hand."""
    n, m = positions.shape[:2]
    cap = p.capture
    counts = rng.poisson(cap.dropout_rate_hz * n / cap.rate_hz, size=m)
    marker = np.repeat(np.arange(m), counts)
    start = rng.integers(0, n, size=marker.size)
    length = np.ceil(rng.exponential(cap.dropout_mean_s * cap.rate_hz, size=marker.size))
    stop = np.minimum(start + length.astype(np.int64), n)
    edges = np.zeros((n + 1, m), dtype=np.int32)
    np.add.at(edges, (start, marker), 1)
    np.add.at(edges, (stop, marker), -1)
    # counts of open episodes: int32 holds them (no int64 copy of the frames)
    valid: npt.NDArray[np.bool_] = np.cumsum(edges[:n], axis=0, out=edges[:n]) == 0
    for part in PART_MARKERS:
        j = MARKER_NAMES.index(part)
        near = np.linalg.norm(right_tip - scene.parts[part], axis=1) < cap.occlusion_radius_m
        valid[:, j] &= ~near
    return valid
