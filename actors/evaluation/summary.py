"""An evaluation's runs summarised: Table I, the noise sweep, the fits, the goals, the protocol.

The result is the plain dict written as `results.json`; the report and the figures are drawn
from it (and from the one run kept for Fig. 3).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from actors.evaluation import stats
from actors.evaluation.config import BEHAVIOURS, EvaluationConfig
from actors.evaluation.errors import EvaluationError
from actors.evaluation.evaluate import Evaluation
from actors.evaluation.runs import RunResult
from actors.scenario import NOISE_LEVELS

# The paper's evaluation: 6 scenarios x (1 + 20 levels), each at least 180 s of robot time.
FULL_RUNS = 126
FULL_MIN_ROBOT_S = 180.0
SPEED_GOAL_S = 60.0
MEMORY_GOAL_MB = 2048.0


def results_json(ev: Evaluation, cfg: EvaluationConfig) -> dict[str, Any]:
    """The results.json content."""
    reported = [r for r in ev.results if r.source.group == "reported"]
    if not any(r.level == 0.0 for r in reported):
        raise EvaluationError("no noise-free run of a reported scenario")
    out: dict[str, Any] = {
        "table1": _table(reported, cfg),
        "groups": {g: _table([r for r in ev.results if r.source.group == g], cfg)
                   for g in ("calibration", "heldout")
                   if any(r.source.group == g for r in ev.results)},
        "noise": _noise(reported, cfg),
    }
    out["fits"] = _fits(out["noise"], cfg)
    out["findings"] = _findings(out["noise"], cfg)
    out.update(_timing(ev))
    out["explainer_looks_at_robot"] = stats.summarize(
        [r.metrics["human_looks_at_robot"] for r in reported if r.level == 0.0]).as_dict()
    out["truth"] = {r.scenario: r.truth or "the generator's true head pose"
                    for r in reported if r.level == 0.0}
    # marker noise does not reach a head pose that comes from a tracker's export
    out["noise_not_applied"] = sorted(b.name for b in ev.built
                                      if b.tracked_head and b.source.group == "reported")
    out["calibration"] = _calibration(ev, cfg)
    out["resumed_runs"] = ev.resumed
    out["goals"] = _goals(out, cfg)
    out["definitions"] = DEFINITIONS
    out["runs"] = [_run_row(r) for r in ev.results]
    out["partial"] = ev.partial
    out["n_planned"] = ev.n_planned or len(ev.results)
    out["missing"] = list(ev.missing)
    out["stopped_by"] = ev.stopped_by
    return out


DEFINITIONS = {
    "percent_of_time": "head pose resampled at run.metrics_rate_hz (zero-order hold) from its "
                       "first sample to the end of the run; percent of samples in the behaviour",
    "std": "sample standard deviation over scenarios (ddof = 1)",
    "error": "(simulation mean - H-H mean) / H-H mean (paper section IV), signed, as a fraction",
    "inverse_snr": "N/S, mean absolute noise over mean absolute raw marker coordinate (amplitude "
                   "ratio): equal to the error level as a fraction",
    "rejection": "max over levels in (0, goals.rejection_below] of |error(level) - error(0)| / "
                 "level: the share of the input error that reaches the behaviour error",
    "rejection_slope": "|slope| of the least-squares line of error(level) against the level "
                       "over the levels in [0, goals.rejection_below], with its standard "
                       "error (rejection_slope_se): the same share from every level at once; "
                       "the rejection goal is judged on it (the single-level ratio at 5% is "
                       "mostly the runs' scatter divided by 0.05)",
    "growth": "|error(max level) - error(0)| / max level: below 1, the behaviour error grew "
              "more slowly than the input error over the whole sweep",
    "worst_ratio": "max over noisy levels of |error(level) - error(0)| / level: below 1, it "
                   "grew more slowly at every level",
}


def _table(runs: Sequence[RunResult], cfg: EvaluationConfig) -> dict[str, Any]:
    clean = {r.scenario: r.metrics for r in runs if r.level == 0.0}
    if not clean:
        return {}
    t = stats.table1(clean, BEHAVIOURS)
    table: dict[str, Any] = {}
    for b, s in t.items():
        row: dict[str, Any] = {**s.as_dict(), "hh": cfg.reference.get(b),
                               "paper_mean": cfg.paper[b].mean, "paper_std": cfg.paper[b].std,
                               "per_scenario": {k: v[b] for k, v in clean.items()}}
        table[b] = row
    table["scenarios"] = sorted(clean)
    table["seeds"] = sorted({r.seed for r in runs if r.level == 0.0})
    return table


def _noise(runs: Sequence[RunResult], cfg: EvaluationConfig) -> dict[str, Any]:
    levels = sorted({r.level for r in runs})
    noise: dict[str, Any] = {"levels": levels,
                             "inverse_snr": stats.inverse_snr(levels).tolist()}
    for b in BEHAVIOURS:
        means, stds = [], []
        for lv in levels:
            s = stats.summarize([r.metrics[b] for r in runs if r.level == lv])
            means.append(s.mean)
            stds.append(s.std)
        entry: dict[str, Any] = {"mean": means, "std": stds,
                                 "n": [sum(r.level == lv for r in runs) for lv in levels]}
        if b in cfg.reference:
            entry["error"] = stats.behaviour_error(means, cfg.reference[b]).tolist()
        noise[b] = entry
    return noise


def _fits(noise: dict[str, Any], cfg: EvaluationConfig) -> dict[str, Any]:
    fits: dict[str, Any] = {}
    x = noise["inverse_snr"]
    for b in BEHAVIOURS:
        if b not in cfg.reference or len(x) < 4:
            continue
        y = noise[b]["error"]
        lin, quad = stats.fit_polynomial(x, y, 1), stats.fit_polynomial(x, y, 2)
        fits[b] = {"x": "inverse_snr", "y": "error", "linear": lin.as_dict(),
                   "quadratic": quad.as_dict(),
                   "better": "quadratic" if quad.adjusted_r2 > lin.adjusted_r2 else "linear"}
    return fits


def _findings(noise: dict[str, Any], cfg: EvaluationConfig) -> dict[str, Any]:
    lv = noise["levels"]
    found: dict[str, Any] = {}
    if len(lv) < 2 or lv[0] != 0.0:
        return found
    for b in BEHAVIOURS:
        if b not in cfg.reference:
            continue
        err = noise[b]["error"]
        worst, at = stats.worst_ratio(lv, err)
        entry: dict[str, Any] = {"growth": stats.growth_ratio(lv, err), "worst_ratio": worst,
                                 "worst_level": at, "slower_at_every_level": worst < 1.0}
        noisy = sum(0 < x <= cfg.goals.rejection_below + 1e-12 for x in lv)
        if noisy:
            entry["rejection"] = stats.rejection(lv, err, cfg.goals.rejection_below)
        if noisy >= 2:  # a line through 0 and one noisy level says nothing of its scatter
            slope, se = stats.rejection_slope(lv, err, cfg.goals.rejection_below)
            entry["rejection_slope"], entry["rejection_slope_se"] = slope, se
        found[b] = entry
    return found


def _rejection_figure(found: dict[str, Any]) -> tuple[str, float]:
    """How a behaviour's noise rejection reads, and the figure its goal is judged on: the
    slope when there are levels enough for one, else the single level's ratio."""
    single = float(found["rejection"])
    if "rejection_slope" not in found:
        return f"{single:.3f} (one level: no slope)", single
    slope, se = float(found["rejection_slope"]), float(found["rejection_slope_se"])
    return f"slope {slope:.3f} ± {se:.3f} (largest single level {single:.3f})", slope


def _timing(ev: Evaluation) -> dict[str, Any]:
    robot = sum(r.robot_s for r in ev.results)
    cpu = sum(r.cpu_s for r in ev.results) + sum(b.cpu_s for b in ev.built)
    return {
        "wall_s": ev.wall_s,
        "robot_s": robot,
        "n_runs": len(ev.results),
        "jobs": ev.jobs,
        "cpu_count": _cpus(),
        "min_run_robot_s": min(r.robot_s for r in ev.results),
        "robot_s_per_wall_s": robot / ev.wall_s if ev.wall_s > 0 else None,
        "run_wall_s_sum": sum(r.wall_s for r in ev.results),
        "build_s_sum": sum(b.build_s for b in ev.built),
        # Load-independent: what the work costs in CPU, and the wall time it would take on
        # `jobs` otherwise idle cores (an estimate, next to the measured wall_s).
        "cpu_s_sum": cpu,
        "idle_wall_estimate_s": cpu / ev.jobs,
        "peak_rss_mb": ev.peak_rss_mb,
        "peak_rss_bound_mb": ev.peak_rss_bound_mb,
        "duration_s": ev.plan.duration_s,
        "levels": list(ev.plan.levels),
    }


def _cpus() -> int:
    return os.cpu_count() or 1


def _calibration(ev: Evaluation, cfg: EvaluationConfig) -> dict[str, Any]:
    p = cfg.protocol
    used = {g: sorted({r.seed for r in ev.results if r.source.group == g})
            for g in ("reported", "calibration", "heldout")}
    overlap = sorted(set(used["reported"]) & set(p.calibration_seeds))
    return {
        "config": cfg.file,
        "calibrated": p.calibrated,
        "calibration_seeds": list(p.calibration_seeds),
        "reported_seeds_config": list(p.reported_seeds),
        "heldout_seeds": list(p.heldout_seeds),
        "seeds_run": used,
        "reported_overlaps_calibration": overlap,
        "disjoint": not overlap,
    }


def _goals(out: dict[str, Any], cfg: EvaluationConfig) -> list[dict[str, Any]]:
    g = cfg.goals
    goals: list[dict[str, Any]] = []
    for group, table in (("reported", out["table1"]), *out["groups"].items()):
        for b in ("mutual_gaze", "gaze_toward_instructor"):
            if b not in table or b not in cfg.reference:
                continue
            row, hh = table[b], cfg.reference[b]
            goals.append(_goal(f"{group}: {b} within {g.within_points:g} points of H-H {hh:g}%",
                               f"{row['mean']:.2f}% ({row['mean'] - hh:+.2f})",
                               abs(row["mean"] - hh) <= g.within_points))
            frac = row["std"] / row["mean"] if row["mean"] else float("inf")
            goals.append(_goal(f"{group}: {b} s.d. under {100 * g.std_fraction:g}% of the mean",
                               f"{row['std']:.2f} ({100 * frac:.1f}% of the mean)",
                               frac < g.std_fraction))
    for b, f in out["findings"].items():
        goals.append(_goal(f"noise: {b} error grows more slowly than the input error",
                           f"worst |change|/level {f['worst_ratio']:.2f} (at "
                           f"{100 * f['worst_level']:g}%); over the sweep {f['growth']:.3f}",
                           f["slower_at_every_level"]))
        if "rejection" in f:
            text, judged = _rejection_figure(f)
            goals.append(_goal(
                f"noise: {b} rejection below {100 * g.rejection_below:g}% (under "
                f"{g.rejection_tolerance:g} of the input error)", text,
                judged < g.rejection_tolerance))
    for b, fit in out["fits"].items():
        goals.append(_goal(f"noise: quadratic fit of the {b} error better than linear "
                           "(adjusted R^2)",
                           f"linear {fit['linear']['adjusted_r2']:.3f}, quadratic "
                           f"{fit['quadratic']['adjusted_r2']:.3f}", fit["better"] == "quadratic"))
    full = (out["n_runs"] >= FULL_RUNS and out["min_run_robot_s"] >= FULL_MIN_ROBOT_S
            and len(out["levels"]) == len(NOISE_LEVELS))
    note = "" if full else " (not the full evaluation: not comparable)"
    if full and out["resumed_runs"]:  # its wall time covers only the runs of the last part
        full, note = False, f" ({out['resumed_runs']} resumed: the wall time is not all of it)"
    goals.append(_goal(f"speed: {FULL_RUNS} runs of >= {FULL_MIN_ROBOT_S:g} s in <= "
                       f"{SPEED_GOAL_S:g} s wall", f"{out['n_runs']} runs in "
                       f"{out['wall_s']:.1f} s{note}", full and out["wall_s"] <= SPEED_GOAL_S))
    goals.append(_goal(f"memory: peak <= {MEMORY_GOAL_MB / 1024:g} GB",
                       f"{out['peak_rss_mb']:.0f} MB sampled, {out['peak_rss_bound_mb']:.0f} MB "
                       "bound", out["peak_rss_bound_mb"] <= MEMORY_GOAL_MB))
    return goals


def _goal(goal: str, measured: str, met: bool) -> dict[str, Any]:
    return {"goal": goal, "measured": measured, "met": bool(met)}


def _run_row(r: RunResult) -> dict[str, Any]:
    return {"group": r.source.group, "source": r.source.label, "scenario": r.scenario,
            "seed": r.seed, "level": r.level, "metrics": r.metrics, "robot_s": r.robot_s,
            "wall_s": r.wall_s, "pose_samples": r.pose_samples}
