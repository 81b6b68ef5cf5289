"""configs/evaluation.toml: the comparison values, the goals and the honest protocol."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from actors.evaluation import EvaluationConfig, load_evaluation_config, run_specs
from actors.evaluation.cli import make_plan, register
from actors.evaluation.config import DEFAULT_CONFIG
from actors.scenario import NOISE_LEVELS, load_config
from eica_async import ConfigError


def _parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    return parser.parse_args(["evaluate", *argv])


def test_the_default_config_loads_with_the_comparison_values(cfg: EvaluationConfig) -> None:
    assert cfg.reference == {"mutual_gaze": 30.0, "gaze_toward_instructor": 75.0}
    assert "mutual_attention" not in cfg.reference  # "unknown" in the paper
    assert cfg.paper["gaze_toward_instructor"].mean == 77.87
    assert cfg.gaze_config.name == "gaze.toml" and cfg.gaze_config.exists()


def test_the_reported_seeds_are_the_builtins_and_disjoint_from_calibration(
        cfg: EvaluationConfig) -> None:
    builtin = {b.seed for b in load_config(cfg.scenario_config).builtin}
    p = cfg.protocol
    assert set(p.reported_seeds) == builtin
    assert not set(p.calibration_seeds) & builtin
    assert not set(p.calibration_seeds) & set(p.heldout_seeds)


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    text = DEFAULT_CONFIG.read_text()
    assert old in text
    path = tmp_path / "evaluation.toml"
    path.write_text(text.replace(old, new))
    return path


def test_calibrating_on_a_reported_seed_is_refused(tmp_path: Path) -> None:
    path = _edited(tmp_path, "calibration_seeds = [1,", "calibration_seeds = [104,")
    with pytest.raises(ConfigError, match=r"protocol\.calibration_seeds.*104"):
        load_evaluation_config(path)


def test_a_mistyped_value_names_the_file_and_key(tmp_path: Path) -> None:
    path = _edited(tmp_path, "metrics_rate_hz = 50.0", 'metrics_rate_hz = "fast"')
    with pytest.raises(ConfigError, match=r"evaluation\.toml: run\.metrics_rate_hz: expected"):
        load_evaluation_config(path)
    path = _edited(tmp_path, "fig3_scenario = 1 ", "")
    with pytest.raises(ConfigError, match=r"run\.fig3_scenario"):
        load_evaluation_config(path)


def test_the_default_plan_is_the_papers_126_runs(cfg: EvaluationConfig) -> None:
    plan = make_plan(_parse(), cfg)
    specs = run_specs(plan, cfg)
    assert len(specs) == 6 * (1 + len(NOISE_LEVELS)) == 126
    assert sum(s.keep_series for s in specs) == 1  # Fig. 3's run
    assert len({(s.source, s.level) for s in specs}) == 126
    assert {s.noise_seed for s in specs} == {cfg.noise_seed_base + k for k in range(1, 7)}


def test_seeds_and_the_calibration_check_add_noise_free_runs(cfg: EvaluationConfig) -> None:
    plan = make_plan(_parse("--seeds", "5", "6", "--levels", "0.5", "--calibration-check"), cfg)
    groups = [s.group for s in plan.sources]
    n_cal, n_held = len(cfg.protocol.calibration_seeds), len(cfg.protocol.heldout_seeds)
    assert groups == ["reported"] * 2 + ["calibration"] * n_cal + ["heldout"] * n_held
    specs = run_specs(plan, cfg)
    # reported: noise-free + 0.5; the others noise-free only
    assert len(specs) == 2 * 2 + n_cal + n_held
    assert make_plan(_parse("--levels"), cfg).levels == ()
