"""The synthetic explainer's parameters as validated value objects, loaded from TOML.

`configs/scenario.toml` holds every value with its source. Loading checks every key against
these dataclasses: a missing, unknown or mistyped key is a ConfigError naming the file, the
key path and what was expected.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from eica_async import ConfigError, build
from eica_async.lowlevel import merge

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "scenario.toml"
Vec = tuple[float, ...]


@dataclass(frozen=True, slots=True)
class CaptureParams:
    rate_hz: float
    marker_noise_m: float
    dropout_rate_hz: float
    dropout_mean_s: float
    occlusion_radius_m: float
    burst_rate_hz: float = 0.0
    """bursts per second in which several markers of one body part drop out together; 0: none"""
    burst_fraction: float = 0.5
    """chance that each marker of the part is among those a burst hides"""
    burst_mean_s: float = 0.3
    """mean length of a burst, exponential"""
    burst_repeat: int = 1
    """most drop-outs a burst comes as (uniform 1..this, close together: a flickering marker)"""


@dataclass(frozen=True, slots=True)
class SoundParams:
    rate_hz: int
    f0_hz: float
    f0_jitter: float
    harmonics: int
    syllable_rate_hz: float
    envelope_floor: float
    amplitude: float
    noise_fraction: float
    ramp_s: float


@dataclass(frozen=True, slots=True)
class SpeechParams:
    lead_in_s: float
    utterance_mean_s: float
    utterance_sd_s: float
    utterance_min_s: float
    pause_mean_s: float
    pause_sd_s: float
    pause_min_s: float
    step_pause_s: float
    utterances_per_step: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class GazeParams:
    listener_fraction: float
    look_mean_s: float
    look_sd_s: float
    look_min_s: float
    min_away_s: float
    away_lead_s: float
    part_probability: float
    turn_base_s: float
    turn_per_deg_s: float
    away_offset_deg: float


@dataclass(frozen=True, slots=True)
class EyeHeadParams:
    """How the head and the eyes share a gaze shift (docs/decisions/0100-eye-head.md)."""

    enabled: bool = False
    """False: the head points at the target (the old explainer), the eyes stay centred"""
    eye_only_range_deg: tuple[float, ...] = (15.0, 15.0)
    """[min, max] of the explainer's eye-only range: a target this close to where the head
    points is reached by the eyes alone (drawn once per explainer, uniform)"""
    head_slope: tuple[float, ...] = (1.0, 1.0)
    """[min, max] of the head's share of the shift beyond the eye-only range (per explainer)"""
    eye_range_deg: float = 40.0
    """the eyes never turn farther than this in the head (the head makes up the rest)"""
    saccade_base_s: float = 0.025
    """gaze shift duration = base + per_deg * amplitude (the saccades' main sequence)"""
    saccade_per_deg_s: float = 0.0025
    head_delay_s: float = 0.05
    """the head starts moving this long after the eyes"""


@dataclass(frozen=True, slots=True)
class DwellParams:
    """Short glances inside a look at a part, so that dwell times vary."""

    glance_probability: float = 0.0
    """chance that a look at a part is broken by a glance at another part; 0: none"""
    glance_mean_s: float = 0.6
    glance_sd_s: float = 0.3
    glance_min_s: float = 0.25
    """the glance's dwell, gamma distributed, and the least dwell left on either side"""


@dataclass(frozen=True, slots=True)
class HeadbandParams:
    """The headband is not on the head's axis: a fixed rotation and shift per explainer."""

    tilt_deg: float = 0.0
    """each of yaw, pitch and roll of the band off the head's axes, uniform in +-this"""
    shift_m: float = 0.0
    """each coordinate of the band's shift off the eyes' midpoint, uniform in +-this"""


@dataclass(frozen=True, slots=True)
class ConfirmParams:
    duration_s: tuple[float, ...]
    lead_s: float
    nods: int
    nod_amplitude_deg: float
    nod_freq_hz: float


@dataclass(frozen=True, slots=True)
class PointingParams:
    probability: float
    start_delay_s: float
    reach_s: float
    retract_delay_s: float
    hover_m: float
    press_m: float
    knob_turn_deg: float
    onset_sd_s: float = 0.0
    """s.d. of the gesture's onset around its mean (negative: the hand leads the gaze); 0: the
    old fixed onset"""


@dataclass(frozen=True, slots=True)
class BodyParams:
    head_position: Vec
    shoulder_drop_m: float
    shoulder_half_width_m: float
    rest_hand_down_m: float
    rest_hand_forward_m: float
    finger_length_m: float
    palm_offset_m: float
    palm_half_thickness_m: float
    wrist_radius_m: float
    sway_m: float
    sway_deg: float
    sway_hz: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class SceneParams:
    robot_position: Vec
    robot_yaw_deg: float
    robot_face: Vec
    parts: dict[str, Vec]
    head_layout: tuple[Vec, ...]


@dataclass(frozen=True, slots=True)
class MetricTolerances:
    face_deg: float
    object_deg: float


@dataclass(frozen=True, slots=True)
class BuiltinSpec:
    name: str
    seed: int
    duration_s: float
    steps: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class RandomScriptParams:
    steps: tuple[int, ...]
    duration_s: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class GeneratorParams:
    """Everything `generate` needs (the metrics' tolerances and built-ins travel beside it)."""

    capture: CaptureParams
    sound: SoundParams
    speech: SpeechParams
    gaze: GazeParams
    confirm: ConfirmParams
    pointing: PointingParams
    body: BodyParams
    scene: SceneParams
    eye_head: EyeHeadParams = EyeHeadParams()
    dwell: DwellParams = DwellParams()
    headband: HeadbandParams = HeadbandParams()


@dataclass(frozen=True, slots=True)
class ScenarioConfig:
    generator: GeneratorParams
    metrics: MetricTolerances
    random_script: RandomScriptParams
    builtin: tuple[BuiltinSpec, ...]


def load_config(path: str | Path = DEFAULT_CONFIG) -> ScenarioConfig:
    """Read and validate a scenario config file (on top of its `extends` base, if any)."""
    file = str(path)
    cfg = build(ScenarioConfig, _table(Path(path), ()), file, "")
    _check(cfg, file)
    return cfg


def _table(path: Path, seen: tuple[Path, ...]) -> dict[str, Any]:
    """The file's table on top of its ``extends`` chain (a path relative to the file)."""
    file = str(path)
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(file, "<file>", "a readable TOML file", str(exc)) from exc
    base = table.pop("extends", None)
    if base is None:
        return table
    if not isinstance(base, str):
        raise ConfigError(file, "extends", "the path of a base scenario config", base)
    parent = path.parent / base
    chain = (*seen, path.resolve())
    if parent.resolve() in chain:
        raise ConfigError(file, "extends", "a base that does not extend this file again",
                          " -> ".join(p.name for p in (*chain, parent)))
    if not parent.is_file():
        raise ConfigError(file, "extends", "an existing scenario config", str(parent))
    return merge(_table(parent, chain), table)


def as_dict(value: Any) -> Any:
    """A dataclass tree as plain dicts/lists (for metadata)."""
    return dataclasses.asdict(value)


def _check(cfg: ScenarioConfig, file: str) -> None:
    """Range checks that the type checks cannot express."""
    g = cfg.generator
    checks: list[tuple[bool, str, str, object]] = [
        (0.0 < g.gaze.listener_fraction < 1.0, "generator.gaze.listener_fraction",
         "a fraction in (0, 1)", g.gaze.listener_fraction),
        (g.capture.rate_hz > 0, "generator.capture.rate_hz", "> 0", g.capture.rate_hz),
        (g.sound.rate_hz > 0, "generator.sound.rate_hz", "> 0", g.sound.rate_hz),
        (len(g.body.head_position) == 3, "generator.body.head_position", "3 numbers",
         g.body.head_position),
        (len(g.scene.head_layout) == 8 and all(len(p) == 3 for p in g.scene.head_layout),
         "generator.scene.head_layout", "8 points of 3 numbers", g.scene.head_layout),
        (len(g.speech.utterances_per_step) == 2, "generator.speech.utterances_per_step",
         "[min, max]", g.speech.utterances_per_step),
        (len(g.confirm.duration_s) == 2, "generator.confirm.duration_s", "[min, max]",
         g.confirm.duration_s),
        (_range_ok(g.eye_head.eye_only_range_deg, 0.0, 90.0),
         "generator.eye_head.eye_only_range_deg", "[min, max] with 0 <= min <= max <= 90",
         g.eye_head.eye_only_range_deg),
        (_range_ok(g.eye_head.head_slope, 0.0, 1.0), "generator.eye_head.head_slope",
         "[min, max] with 0 <= min <= max <= 1", g.eye_head.head_slope),
        (0.0 < g.eye_head.eye_range_deg <= 90.0, "generator.eye_head.eye_range_deg",
         "in (0, 90]", g.eye_head.eye_range_deg),
        (g.eye_head.saccade_base_s > 0 and g.eye_head.saccade_per_deg_s >= 0,
         "generator.eye_head.saccade_base_s", "> 0 (and saccade_per_deg_s >= 0)",
         g.eye_head.saccade_base_s),
        (g.eye_head.head_delay_s >= 0, "generator.eye_head.head_delay_s", ">= 0",
         g.eye_head.head_delay_s),
        (0.0 <= g.dwell.glance_probability <= 1.0, "generator.dwell.glance_probability",
         "a probability in [0, 1]", g.dwell.glance_probability),
        (g.dwell.glance_mean_s > 0 and g.dwell.glance_sd_s > 0 and g.dwell.glance_min_s >= 0,
         "generator.dwell.glance_mean_s", "glance_mean_s, glance_sd_s > 0, glance_min_s >= 0",
         g.dwell.glance_mean_s),
        (g.capture.burst_rate_hz >= 0, "generator.capture.burst_rate_hz", ">= 0",
         g.capture.burst_rate_hz),
        (0.0 <= g.capture.burst_fraction <= 1.0, "generator.capture.burst_fraction",
         "a probability in [0, 1]", g.capture.burst_fraction),
        (g.capture.burst_mean_s > 0, "generator.capture.burst_mean_s", "> 0",
         g.capture.burst_mean_s),
        (g.capture.burst_repeat >= 1, "generator.capture.burst_repeat", ">= 1",
         g.capture.burst_repeat),
        (g.pointing.onset_sd_s >= 0, "generator.pointing.onset_sd_s", ">= 0",
         g.pointing.onset_sd_s),
        (0.0 <= g.headband.tilt_deg <= 45.0, "generator.headband.tilt_deg", "in [0, 45]",
         g.headband.tilt_deg),
        (0.0 <= g.headband.shift_m <= 0.1, "generator.headband.shift_m", "in [0, 0.1]",
         g.headband.shift_m),
    ]
    for ok, key, expected, got in checks:
        if not ok:
            raise ConfigError(file, key, expected, got)


def _range_ok(pair: tuple[float, ...], lo: float, hi: float) -> bool:
    return len(pair) == 2 and lo <= pair[0] <= pair[1] <= hi
