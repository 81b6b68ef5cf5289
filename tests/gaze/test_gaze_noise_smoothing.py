"""Human-Head smooths more when its fit residual says the markers are noisy, and exactly as
configured when they are not."""

from __future__ import annotations

import numpy as np

from actors.gaze.messages import HeadPose
from actors.gaze.session import run_scenario
from actors.scenario.generator import generate_for_seed
from actors.scenario.metrics import human_pose_at
from eica_async import Message

SECONDS = 12.0
FIXED = {"human_head.noise_ref_m": 0.0}


def _directions(level: float, overrides: dict[str, object],
                seconds: float = SECONDS) -> tuple[np.ndarray, np.ndarray]:
    poses: list[HeadPose] = []

    def tap(_key: str, msg: Message) -> None:
        if isinstance(msg, HeadPose) and msg.valid:
            poses.append(msg)

    scenario = generate_for_seed(3, seconds)
    run_scenario(scenario, noise_level=level, noise_seed=11, overrides=overrides,
                 taps={"percept/human_head": tap})
    stamps = np.array([p.stamp for p in poses])
    seen = np.array([p.direction for p in poses])
    _, truth = human_pose_at(scenario, stamps)
    cos = (seen * truth).sum(axis=1) / np.linalg.norm(truth, axis=1)
    return seen, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def test_noise_free_markers_are_smoothed_as_configured() -> None:
    adaptive, _ = _directions(0.0, {})
    fixed, _ = _directions(0.0, FIXED)
    assert np.array_equal(adaptive, fixed)


def _jitter_deg(directions: np.ndarray) -> float:
    """Median angle between consecutive estimates: the noise left after smoothing (the
    head itself turns far less than that in one 20 ms step, most of the time)."""
    cos = (directions[1:] * directions[:-1]).sum(axis=1)
    return float(np.median(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))))


def test_noisy_markers_are_smoothed_more() -> None:
    adaptive, _ = _directions(0.25, {})
    fixed, _ = _directions(0.25, FIXED)
    _, truth = _directions(0.0, FIXED)
    # the configured noise_ref_m (gaze.toml) is well under the fit residual at 25% noise
    assert _jitter_deg(adaptive) < 0.6 * _jitter_deg(fixed), (
        _jitter_deg(adaptive), _jitter_deg(fixed), _jitter_deg(truth))


def _noise_and_spreads(level: float, overrides: dict[str, object]) -> tuple[list[float],
                                                                            list[float]]:
    """The noise ratios Human-Head published, and the spread of every gaze-map component
    when it was first seen."""
    ratios: list[float] = []
    first: dict[int, float] = {}

    def on_noise(_key: str, msg: Message) -> None:
        ratios.append(msg.values["ratio"])  # type: ignore[attr-defined]

    def on_map(_key: str, msg: Message) -> None:
        for i, s in zip(msg.ids.tolist(), msg.sigmas.tolist(), strict=True):  # type: ignore[attr-defined]
            first.setdefault(i, s)

    run_scenario(generate_for_seed(3, SECONDS), noise_level=level, noise_seed=11,
                 overrides=overrides,
                 taps={"percept/human_head_noise": on_noise, "percept/gaze_map": on_map})
    return ratios, list(first.values())


def test_clean_markers_report_no_noise_and_keep_the_configured_spread() -> None:
    ratios, spreads = _noise_and_spreads(0.0, {})
    assert ratios == []  # nothing is published while the fit is clean
    assert spreads and set(spreads) == {0.05}  # gaze.toml's sigma0: every component starts so


def test_noisy_markers_widen_new_gaze_map_components() -> None:
    ratios, spreads = _noise_and_spreads(0.25, {})
    _, fixed = _noise_and_spreads(0.25, {"gaze_map.spread_with_noise": False})
    assert ratios and max(ratios) > 1.5  # the residual at 25% is well over noise_ref_m
    assert set(fixed) == {0.05}
    # components made once the noise is known start wider (up to sigma_max, 0.15)
    assert max(spreads) > 0.075 and max(spreads) <= 0.15
    assert np.median(spreads) > 0.05


def test_two_stage_smoothing_tracks_the_head_closer_and_steadier_than_one_stage() -> None:
    # Same filter gains either way; only what is low-passed differs (gaze.toml: smooth_cross).
    # 20 s: the first seconds are the filter's warm-up, where both are as far off.
    off = {"human_head.smooth_cross": False}
    two_stage, cross = _directions(0.25, {}, 20.0)
    one_stage, directions = _directions(0.25, off, 20.0)
    assert cross.mean() < 0.95 * directions.mean(), (cross.mean(), directions.mean())
    assert np.median(cross) < 0.85 * np.median(directions)
    assert _jitter_deg(two_stage) < 0.5 * _jitter_deg(one_stage)
    _, clean_cross = _directions(0.0, {}, 20.0)
    _, clean_directions = _directions(0.0, off, 20.0)
    assert abs(np.median(clean_cross) - np.median(clean_directions)) < 0.1
