"""The statistics of the paper's §IV: Table I, the error against the human-human value, the
noise sweep's per-level means, and the polynomial fits against the inverse SNR.

Definitions (documented in the report):

- Table I: over the scenarios' noise-free runs, the mean and the sample standard deviation
  (ddof = 1; the paper does not say which) of the percent of time in each behaviour.
- Error in behaviour X (paper §IV): (simulation mean - H-H mean) / H-H mean, signed.
- Inverse SNR: noise over signal as amplitudes, N / S with N the mean absolute noise and S the
  mean absolute raw marker coordinate. That is exactly the paper's error level as a fraction
  (`actors.scenario.noise`), so Fig. 8's axis is the error level; a power SNR would be (N / S)^2
  up to a distribution constant, and "grows with the square of the inverse SNR" would then be
  linear in it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from actors.evaluation.errors import EvaluationError


@dataclass(frozen=True, slots=True)
class Summary:
    """Mean and sample s.d. of one behaviour over scenarios (percent)."""

    mean: float
    std: float
    n: int

    def as_dict(self) -> dict[str, float | int]:
        return {"mean": self.mean, "std": self.std, "n": self.n}


@dataclass(frozen=True, slots=True)
class Fit:
    """A least-squares polynomial y = sum_k c_k x^k, with its goodness of fit."""

    degree: int
    coefficients: tuple[float, ...]  # c_0 (intercept) first
    r2: float
    adjusted_r2: float  # penalises the extra parameters: the fair comparison of two degrees

    def __call__(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        return np.asarray(np.polynomial.polynomial.polyval(np.asarray(x, float),
                                                           self.coefficients), dtype=np.float64)

    def as_dict(self) -> dict[str, object]:
        return {"degree": self.degree, "coefficients": list(self.coefficients), "r2": self.r2,
                "adjusted_r2": self.adjusted_r2}


def summarize(values: Sequence[float] | npt.ArrayLike) -> Summary:
    """Mean and sample s.d. (0 for a single value)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size == 0:
        raise EvaluationError("no values to summarize")
    std = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return Summary(float(v.mean()), std, int(v.size))


def table1(per_scenario: Mapping[str, Mapping[str, float]],
           behaviours: Sequence[str]) -> dict[str, Summary]:
    """Table I from {scenario: {behaviour: percent}} (the noise-free runs)."""
    if not per_scenario:
        raise EvaluationError("Table I needs at least one scenario")
    return {b: summarize([m[b] for m in per_scenario.values()]) for b in behaviours}


def behaviour_error(mean: float | npt.ArrayLike, reference: float) -> npt.NDArray[np.float64]:
    """The paper's error in a behaviour: (simulation mean - H-H mean) / H-H mean."""
    if reference == 0:
        raise EvaluationError("the reference value must be non-zero")
    return (np.asarray(mean, dtype=np.float64) - reference) / reference


def inverse_snr(level: float | npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Noise over signal (amplitudes) for an error level given as a fraction: the level itself."""
    return np.asarray(level, dtype=np.float64)


def fit_polynomial(x: npt.ArrayLike, y: npt.ArrayLike, degree: int) -> Fit:
    """Least squares of `degree`; R^2 = 1 - SS_res / SS_tot, and the adjusted R^2."""
    xs = np.asarray(x, dtype=np.float64).ravel()
    ys = np.asarray(y, dtype=np.float64).ravel()
    ok = np.isfinite(xs) & np.isfinite(ys)
    xs, ys = xs[ok], ys[ok]
    if xs.size != ys.size or xs.size < degree + 2:
        raise EvaluationError(f"a degree-{degree} fit needs at least {degree + 2} finite points")
    coefficients = np.polynomial.polynomial.polyfit(xs, ys, degree)
    residual = ys - np.polynomial.polynomial.polyval(xs, coefficients)
    ss_res = float(residual @ residual)
    ss_tot = float(((ys - ys.mean()) ** 2).sum())
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else (1.0 if ss_res == 0 else 0.0)
    n = xs.size
    adjusted = 1.0 - (1.0 - r2) * (n - 1) / (n - degree - 1)
    return Fit(degree, tuple(float(c) for c in coefficients), r2, adjusted)


def rejection(levels: npt.ArrayLike, errors: npt.ArrayLike, below: float) -> float:
    """The largest change of the behaviour error (from its noise-free value) per unit of input
    error, over the levels up to `below`: 0 is perfect rejection, 1 lets the input through."""
    lv = np.asarray(levels, dtype=np.float64)
    er = np.asarray(errors, dtype=np.float64)
    if lv.size == 0 or lv[0] != 0.0:
        raise EvaluationError("rejection needs the noise-free level first")
    sel = (lv > 0) & (lv <= below + 1e-12)
    if not sel.any():
        raise EvaluationError(f"no noise level in (0, {below}]")
    return float(np.max(np.abs(er[sel] - er[0]) / lv[sel]))


def rejection_slope(levels: npt.ArrayLike, errors: npt.ArrayLike, below: float
                    ) -> tuple[float, float]:
    """|slope| of the least-squares line of the behaviour error against the input error over
    the levels in [0, `below`], and its standard error: the share of the input error that
    reaches the behaviour error, from every level at once. (`rejection`, the largest single
    level's ratio, divides that level's run-to-run scatter by the level: at 5% the scatter of
    a mean over six runs alone gives ratios of a few tenths.)"""
    lv = np.asarray(levels, dtype=np.float64)
    er = np.asarray(errors, dtype=np.float64)
    sel = (lv >= 0.0) & (lv <= below + 1e-12)
    x, y = lv[sel], er[sel]
    if x.size < 3 or not (x > 0).any():
        raise EvaluationError(f"the rejection slope needs 3 levels in [0, {below}], some noisy")
    a = np.stack([np.ones_like(x), x], axis=1)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ coef
    var = float(resid @ resid) / (x.size - 2) * np.linalg.inv(a.T @ a)[1, 1]
    return abs(float(coef[1])), math.sqrt(var)


def worst_ratio(levels: npt.ArrayLike, errors: npt.ArrayLike) -> tuple[float, float]:
    """The largest |error(level) - error(0)| / level over the noisy levels, and its level:
    under 1, the behaviour error grew more slowly than the input error at every level."""
    lv = np.asarray(levels, dtype=np.float64)
    er = np.asarray(errors, dtype=np.float64)
    if lv.size < 2 or lv[0] != 0.0:
        raise EvaluationError("the worst ratio needs the noise-free level first")
    ratio = np.abs(er[1:] - er[0]) / lv[1:]
    k = int(np.argmax(ratio))
    return float(ratio[k]), float(lv[1 + k])


def growth_ratio(levels: npt.ArrayLike, errors: npt.ArrayLike) -> float:
    """How the behaviour error grows against the input error, over the whole sweep: the
    change of the behaviour error from noise-free to the highest level, over that level."""
    lv = np.asarray(levels, dtype=np.float64)
    er = np.asarray(errors, dtype=np.float64)
    if lv.size < 2 or lv[0] != 0.0 or lv[-1] <= 0:
        raise EvaluationError("growth needs the noise-free level first and a noisy level last")
    return float(abs(er[-1] - er[0]) / lv[-1])
