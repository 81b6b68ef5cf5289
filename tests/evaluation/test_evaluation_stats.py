"""Table I, the behaviour error, the fits and the noise findings on constructed inputs."""

from __future__ import annotations

import numpy as np
import pytest

from actors.evaluation import (
    EvaluationError,
    behaviour_error,
    fit_polynomial,
    growth_ratio,
    inverse_snr,
    rejection,
    rejection_slope,
    summarize,
    table1,
    worst_ratio,
)


def test_table1_is_mean_and_sample_sd_over_scenarios() -> None:
    per_scenario = {
        "a": {"mutual_gaze": 30.0, "gaze_toward_instructor": 70.0},
        "b": {"mutual_gaze": 32.0, "gaze_toward_instructor": 80.0},
        "c": {"mutual_gaze": 34.0, "gaze_toward_instructor": 75.0},
    }
    t = table1(per_scenario, ("mutual_gaze", "gaze_toward_instructor"))
    assert t["mutual_gaze"].mean == pytest.approx(32.0)
    assert t["mutual_gaze"].std == pytest.approx(2.0)  # ddof = 1: sqrt((4 + 0 + 4) / 2)
    assert t["gaze_toward_instructor"].mean == pytest.approx(75.0)
    assert t["gaze_toward_instructor"].std == pytest.approx(5.0)
    assert t["mutual_gaze"].n == 3


def test_summary_of_one_value_has_zero_sd_and_of_none_is_an_error() -> None:
    assert summarize([12.5]).std == 0.0
    with pytest.raises(EvaluationError):
        summarize([])
    with pytest.raises(EvaluationError):
        table1({}, ("mutual_gaze",))


def test_behaviour_error_is_relative_to_the_reference() -> None:
    assert behaviour_error(33.0, 30.0) == pytest.approx(0.1)
    assert np.allclose(behaviour_error([15.0, 30.0, 60.0], 30.0), [-0.5, 0.0, 1.0])
    with pytest.raises(EvaluationError):
        behaviour_error(1.0, 0.0)


def test_inverse_snr_is_the_error_level_as_a_fraction() -> None:
    assert np.array_equal(inverse_snr([0.0, 0.05, 1.0]), [0.0, 0.05, 1.0])


def test_a_known_quadratic_is_fitted_exactly() -> None:
    x = np.linspace(0.0, 1.0, 21)
    y = -0.05 - 0.2 * x - 0.6 * x**2
    quad = fit_polynomial(x, y, 2)
    assert quad.coefficients == pytest.approx((-0.05, -0.2, -0.6), abs=1e-10)
    assert quad.r2 == pytest.approx(1.0, abs=1e-12)
    assert quad(0.5) == pytest.approx(-0.05 - 0.1 - 0.15)
    lin = fit_polynomial(x, y, 1)
    assert lin.r2 < 0.99 and lin.adjusted_r2 < quad.adjusted_r2


def test_a_line_is_fitted_exactly_and_the_quadratic_term_vanishes() -> None:
    x = np.linspace(0.0, 1.0, 11)
    y = 0.1 + 0.4 * x
    lin, quad = fit_polynomial(x, y, 1), fit_polynomial(x, y, 2)
    assert lin.coefficients == pytest.approx((0.1, 0.4))
    assert quad.coefficients[2] == pytest.approx(0.0, abs=1e-10)
    assert lin.r2 == pytest.approx(1.0)


def test_r2_of_noisy_data_is_below_one_and_adjusted_below_r2() -> None:
    rng = np.random.default_rng(5)
    x = np.linspace(0.0, 1.0, 21)
    y = 0.3 * x + rng.normal(0.0, 0.05, x.size)
    fit = fit_polynomial(x, y, 2)
    assert 0.0 < fit.r2 < 1.0 and fit.adjusted_r2 < fit.r2


def test_a_fit_needs_enough_finite_points() -> None:
    with pytest.raises(EvaluationError):
        fit_polynomial([0.0, 1.0, np.nan], [1.0, 2.0, 3.0], 1)


def test_rejection_and_growth_on_a_constructed_sweep() -> None:
    levels = np.array([0.0, 0.1, 0.2, 0.3, 1.0])
    errors = np.array([0.05, 0.05, 0.06, 0.15, 0.45])  # flat, then rising
    assert rejection(levels, errors, 0.25) == pytest.approx(0.05)  # (0.06 - 0.05) / 0.2
    assert growth_ratio(levels, errors) == pytest.approx(0.40)
    with pytest.raises(EvaluationError):
        rejection(levels[1:], errors[1:], 0.25)  # no noise-free level first


def test_rejection_slope_uses_every_level_and_says_how_sure_it_is() -> None:
    levels = np.array([0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.5])
    line = 0.05 + 0.2 * levels
    slope, se = rejection_slope(levels, line, 0.25)
    assert slope == pytest.approx(0.2) and se == pytest.approx(0.0, abs=1e-12)
    # one noisy level: the single-level ratio is mostly that level's scatter, the slope is not
    scatter = line + np.array([0.0, 0.02, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert rejection(levels, scatter, 0.25) == pytest.approx(0.6)  # (0.01 + 0.02) / 0.05
    slope, se = rejection_slope(levels, scatter, 0.25)
    assert abs(slope - 0.2) < 0.1 and se > 0.0
    with pytest.raises(EvaluationError):
        rejection_slope(levels[:2], line[:2], 0.25)  # two levels make no line with a scatter


def test_worst_ratio_finds_the_level_where_the_behaviour_moved_most() -> None:
    levels = [0.0, 0.05, 0.5, 1.0]
    errors = [0.10, 0.35, 0.20, -0.20]  # a jump at the first level, as a broken map gives
    worst, at = worst_ratio(levels, errors)
    assert worst == pytest.approx(5.0) and at == 0.05
    assert growth_ratio(levels, errors) == pytest.approx(0.30)
