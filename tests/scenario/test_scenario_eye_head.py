"""The realistic explainer (configs/scenario-realistic.toml): eye-head coordination, glances,
gesture timing, burst drop-outs and an off-axis headband (docs/decisions/0100-0104)."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from actors.scenario import OBJECT_NAMES, Scenario, ScenarioConfig, generate, load_config
from actors.scenario.format import read_scenario, write_scenario
from actors.scenario.generator import head_keys
from actors.scenario.metrics import angle_to
from eica_async import ConfigError

ROOT = Path(__file__).resolve().parents[2]
REALISTIC = ROOT / "configs" / "scenario-realistic.toml"
SCRIPT = ("press button_1", "press button_3", "turn knob", "read lcd")


@pytest.fixture(scope="module")
def realistic_config() -> ScenarioConfig:
    return load_config(REALISTIC)


@pytest.fixture(scope="module")
def realistic(realistic_config: ScenarioConfig) -> Scenario:
    return generate(23, 60.0, SCRIPT, realistic_config.generator, "realistic")


def test_small_shifts_move_the_eyes_only_and_the_head_share_grows() -> None:
    eor, slope, limit = np.radians(15.0), 0.8, np.radians(40.0)
    shares = []
    for amp_deg in (10.0, 20.0, 30.0, 45.0, 60.0, 80.0):
        gaze = np.array([[0.0, 0.0], [np.radians(amp_deg), 0.0]])
        head = head_keys(gaze, eor, slope, limit)
        shares.append(head[1, 0] / gaze[1, 0])
        assert abs(gaze[1, 0] - head[1, 0]) <= limit + 1e-12  # the eyes stay in range
    assert shares[0] == 0.0  # under the eye-only range: no head movement at all
    assert all(b > a for a, b in itertools.pairwise(shares))
    assert shares[-1] > 0.5  # large shifts: the head does most of it


def test_the_eyes_start_off_centre_so_the_return_moves_the_head_less() -> None:
    # Freedman & Sparks 1997: the head's share depends on where the eyes start.
    eor, slope, limit = np.radians(15.0), 0.8, np.radians(40.0)
    out_and_back = np.radians(np.array([[0.0, 0.0], [-45.0, 0.0], [0.0, 0.0]]))
    head = head_keys(out_and_back, eor, slope, limit)
    went, came = head[0, 0] - head[1, 0], head[2, 0] - head[1, 0]
    assert 0.0 < came < went
    assert head[2, 0] < 0.0  # looking back at the listener, the head still points aside


def test_truth_target_is_what_the_eyes_look_at_not_the_head(realistic: Scenario) -> None:
    truth = realistic.truth
    assert truth is not None and truth.gaze is not None
    names = truth.target_names
    points = {"listener": realistic.scene.robot_face,
              **{n: realistic.scene.parts[n] for n in OBJECT_NAMES}}
    eyes_err, head_err = [], []
    for name, point in points.items():
        frames = truth.target == names.index(name)
        if not frames.any():
            continue
        pos = truth.position[frames].astype(float)
        eyes_err.append(angle_to(pos, truth.gaze[frames].astype(float), point))
        head_err.append(angle_to(pos, truth.direction[frames].astype(float), point))
    eyes, head = np.degrees(np.concatenate(eyes_err)), np.degrees(np.concatenate(head_err))
    assert np.median(eyes) < 1.5  # the eyes are on the attended target
    assert np.median(head) > 6.0  # the head is not
    assert np.percentile(eyes, 90) < np.percentile(head, 50)


def test_the_eyes_stay_within_their_range_in_the_head(
    realistic: Scenario, realistic_config: ScenarioConfig
) -> None:
    truth = realistic.truth
    assert truth is not None and truth.gaze is not None
    cos = np.clip((truth.direction.astype(float) * truth.gaze).sum(axis=1), -1.0, 1.0)
    # yaw/pitch limited to the range; the 3-D angle is no larger than that norm
    limit = realistic_config.generator.eye_head.eye_range_deg
    assert np.degrees(np.arccos(cos)).max() <= limit + 0.5


def test_the_explainers_traits_are_drawn_per_seed_and_recorded(
    realistic_config: ScenarioConfig,
) -> None:
    a = generate(1, 10.0, SCRIPT, realistic_config.generator).meta["explainer"]
    b = generate(2, 10.0, SCRIPT, realistic_config.generator).meta["explainer"]
    e = realistic_config.generator.eye_head
    for m in (a, b):
        assert e.eye_only_range_deg[0] <= m["eye_only_range_deg"] <= e.eye_only_range_deg[1]
        assert e.head_slope[0] <= m["head_slope"] <= e.head_slope[1]
    assert a["head_slope"] != b["head_slope"]


def test_the_same_seed_makes_the_same_realistic_scenario(
    realistic_config: ScenarioConfig,
) -> None:
    a = generate(5, 15.0, SCRIPT, realistic_config.generator)
    b = generate(5, 15.0, SCRIPT, realistic_config.generator)
    assert a.truth is not None and b.truth is not None
    assert a.truth.gaze is not None and b.truth.gaze is not None
    assert np.array_equal(a.positions, b.positions, equal_nan=True)
    assert np.array_equal(a.truth.gaze, b.truth.gaze)
    assert np.array_equal(a.truth.target, b.truth.target)


def test_the_old_explainer_points_the_head_and_has_no_separate_gaze(
    config: ScenarioConfig,
) -> None:
    s = generate(5, 10.0, SCRIPT, config.generator)
    assert s.truth is not None and s.truth.gaze is None
    assert np.array_equal(s.truth.line_of_sight, s.truth.direction)


def test_the_headband_sits_off_the_heads_axis(realistic: Scenario) -> None:
    truth = realistic.truth
    assert truth is not None
    f = int(np.flatnonzero(realistic.valid[:, :8].all(axis=1))[0])
    markers = realistic.positions[f, :8].astype(float) - truth.position[f].astype(float)
    in_head = markers @ truth.rotation[f].astype(float)  # the markers in the head's frame
    layout = realistic.scene.head_layout
    # the band's frame (Kabsch) against the head's: a few degrees apart
    u, _, vt = np.linalg.svd((layout - layout.mean(0)).T @ (in_head - in_head.mean(0)))
    r = (u @ vt).T
    angle = np.degrees(np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0)))
    assert 0.3 < angle < 10.0


def test_drop_outs_come_in_bursts(realistic_config: ScenarioConfig) -> None:
    g = realistic_config.generator
    quiet = dataclasses.replace(g.capture, dropout_rate_hz=0.0, occlusion_radius_m=0.0)
    s = generate(7, 60.0, SCRIPT, dataclasses.replace(g, capture=quiet))
    hidden = ~s.valid[:, :8]
    together = (hidden.sum(axis=1) >= 2).mean()
    assert together > 0.0  # several head markers out at once: only bursts do that here
    off = dataclasses.replace(quiet, burst_rate_hz=0.0)
    assert generate(7, 60.0, SCRIPT, dataclasses.replace(g, capture=off)).valid.all()


def test_glances_make_dwell_times_vary(realistic: Scenario) -> None:
    truth = realistic.truth
    assert truth is not None
    change = np.flatnonzero(np.diff(truth.target.astype(int)) != 0)
    dwell = np.diff(change) / realistic.rate_hz
    assert dwell.min() < 0.8 < dwell.max()
    assert np.std(dwell) > 0.5


def test_the_truth_gaze_survives_a_file(realistic: Scenario, tmp_path: Path) -> None:
    path = tmp_path / "r.mcap"
    write_scenario(path, realistic)
    back = read_scenario(path)
    assert back.truth is not None and back.truth.gaze is not None
    assert realistic.truth is not None and realistic.truth.gaze is not None
    assert np.array_equal(back.truth.gaze, realistic.truth.gaze)


def test_a_config_extends_another_and_bad_ranges_name_their_key(tmp_path: Path) -> None:
    cfg = load_config(REALISTIC)
    assert cfg.generator.eye_head.enabled and cfg.builtin  # the built-ins came from the base
    bad = tmp_path / "bad.toml"
    bad.write_text(f'extends = "{REALISTIC}"\n[generator.eye_head]\nhead_slope = [0.9, 0.6]\n',
                   encoding="utf-8")
    with pytest.raises(ConfigError, match=r"generator\.eye_head\.head_slope"):
        load_config(bad)
    loop = tmp_path / "loop.toml"
    loop.write_text('extends = "loop.toml"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="extends"):
        load_config(loop)
