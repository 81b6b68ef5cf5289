"""The report folder: `report.md`, `results.json` and the figures.

The report states what was run, Table I against the human-human values and the paper's
own results, the noise sweep and the fits, the goals met or not, the calibration protocol,
and, plainly, where and by how much the results differ from the paper's.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from actors.evaluation.config import BEHAVIOURS, EvaluationConfig
from actors.evaluation.evaluate import Evaluation
from actors.evaluation.figures import LABELS, write_figures
from actors.evaluation.store import plain
from actors.evaluation.summary import results_json

FILES = ("report.md", "results.json")


def write_report(out: str | Path, ev: Evaluation, cfg: EvaluationConfig,
                 command: str = "eica evaluate") -> dict[str, Any]:
    """Summarise `ev` and write the report folder; returns the results dict."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    results = results_json(ev, cfg)
    results["command"] = command
    fig3 = next((r for r in ev.results if r.intentionality is not None), None)
    results["figures"] = write_figures(folder, results, fig3)
    results["graph"] = _graph_of(folder, Path(cfg.gaze_config))
    # report.md last: it exists only when the rest is complete (each file written whole)
    _write(folder / "results.json", json.dumps(_plain(results), indent=1) + "\n")
    _write(folder / "report.md", render(results, cfg))
    return results


#: the swarm's picture drawn ahead (`draw_graph_ahead`), by report folder: (config, name)
_GRAPH_AHEAD: dict[Path, tuple[Path, str]] = {}


def draw_graph_ahead(out: Path, gaze_config: Path) -> None:
    """Draw the swarm's picture into ``out`` now, while the runs go on: it depends on the
    gaze config only, and Graphviz's ``dot`` would otherwise run after the last run."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    _GRAPH_AHEAD[folder] = (Path(gaze_config), _graph(folder, Path(gaze_config)))


def _graph_of(folder: Path, gaze_config: Path) -> str:
    ahead = _GRAPH_AHEAD.pop(folder, None)
    if ahead is not None and ahead[0] == gaze_config and (folder / ahead[1]).is_file():
        return ahead[1]
    return _graph(folder, gaze_config)


def _graph(folder: Path, gaze_config: Path) -> str:
    """The swarm the runs started, drawn (``eica graph``): the file name, or why there is none."""
    from eica_async.commands import GraphvizMissing, write_picture

    try:
        return write_picture(gaze_config, folder / "graph.svg").name
    except GraphvizMissing as exc:
        return f"not drawn: {exc}"


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def render(r: dict[str, Any], cfg: EvaluationConfig) -> str:
    """report.md from a results dict."""
    parts = [_partial(r), _head(r), _table1(r), _groups(r), _noise(r), _fits(r),
             _differences(r, cfg), _goals(r), _calibration(r), _figures(r), _definitions(r)]
    return "\n".join(p for p in parts if p) + "\n"


def _head(r: dict[str, Any]) -> str:
    t = r["table1"]
    dur = f", cut to {r['duration_s']:g} s each" if r["duration_s"] else ""
    if r.get("resumed_runs"):
        dur += (f" ({r['resumed_runs']} of them resumed from an earlier part: the wall time "
                "and the memory are the last part's)")
    return (f"# Reactive gaze control: the paper's evaluation (§III–IV), reproduced\n\n"
            f"Command: `{r['command']}`. {r['n_runs']} runs of the full gaze swarm in virtual "
            f"time{dur} on {len(t.get('scenarios', []))} reported scenarios (seeds "
            f"{', '.join(map(str, t.get('seeds', [])))}), noise-free and at "
            f"{len(r['levels'])} error levels; {r['robot_s']:.0f} s of robot time in "
            f"{r['wall_s']:.1f} s of wall time on {r['jobs']} worker(s) "
            f"({r['cpu_count']} cores), peak memory {r['peak_rss_mb']:.0f} MB (sampled; "
            f"upper bound {r['peak_rss_bound_mb']:.0f} MB). The work cost "
            f"{r['cpu_s_sum']:.0f} CPU seconds (scenario generation "
            f"{r['build_s_sum']:.1f} s of it, wall): {r['idle_wall_estimate_s']:.0f} s of wall "
            f"time on {r['jobs']} otherwise idle cores (an estimate; the measured wall time "
            "depends on what else the machine runs).\n\n"
            "The metrics are computed from what the robot did (its head pose, as the executer "
            f"published it) against {_truth(r)}; the human-human "
            "figures are comparison values of `configs/evaluation.toml` only, never inputs "
            "of the controller.\n")


def _partial(r: dict[str, Any]) -> str:
    if not r.get("partial"):
        return ""
    missing = r["missing"]
    shown = ", ".join(missing[:8]) + (f" and {len(missing) - 8} more" if len(missing) > 8
                                      else "")
    by = f", stopped by {r['stopped_by']}" if r.get("stopped_by") else ""
    return (f"> **PARTIAL REPORT: {r['n_runs']} of {r['n_planned']} runs done{by}.** Every "
            "figure below is from the finished runs only (a level's mean may cover fewer "
            "scenarios than another's: `results.json` gives each level's `n`), and the goals "
            f"are not the evaluation's. Missing: {shown}. Continue with the same command and "
            "`--resume`.\n")


def _truth(r: dict[str, Any]) -> str:
    """What the human did, as the metrics took it (one phrase, or one per scenario)."""
    truth: dict[str, str] = r.get("truth", {})
    kinds = set(truth.values())
    if not truth or kinds == {"the generator's true head pose"}:
        return "the explainer's ground-truth head pose (the generator's)"
    if len(kinds) == 1:
        return f"{next(iter(kinds))} (every scenario)"
    return "; ".join(f"`{k}`: {v}" for k, v in sorted(truth.items()))


def _row(name: str, row: dict[str, Any]) -> str:
    hh = f"{row['hh']:g}%" if row.get("hh") is not None else "unknown"
    return (f"| {name} | {row['mean']:.2f}% | {row['std']:.2f}% | {hh} | "
            f"{row['paper_mean']:g}% | {row['paper_std']:g}% |")


def _table1(r: dict[str, Any]) -> str:
    t = r["table1"]
    lines = ["## Table I: simulated against natural behaviour (noise-free runs)\n",
             "| behaviour | simulation mean | simulation s.d. | H-H value | paper mean | "
             "paper s.d. |", "|---|---|---|---|---|---|"]
    lines += [_row(LABELS[b], t[b]) for b in BEHAVIOURS]
    lines += ["", "Per scenario (percent of time):", "",
              "| scenario | " + " | ".join(LABELS[b] for b in BEHAVIOURS) + " |",
              "|---|" + "---|" * len(BEHAVIOURS)]
    for name in t["scenarios"]:
        lines.append(f"| {name} | " + " | ".join(f"{t[b]['per_scenario'][name]:.2f}"
                                                 for b in BEHAVIOURS) + " |")
    e = r["explainer_looks_at_robot"]
    lines += ["", f"Input check: the explainer looks at the robot {e['mean']:.1f}% ± "
              f"{e['std']:.1f} of the time (the synthetic speaker's own figure).\n"]
    return "\n".join(lines)


def _groups(r: dict[str, Any]) -> str:
    if not r["groups"]:
        return ("## Other seeds\n\nNot run here: `eica evaluate --calibration-check` adds the "
                "noise-free runs on the calibration and held-out seeds.\n")
    lines = ["## Other seeds (noise-free)\n", "| set | seeds | behaviour | mean | s.d. | "
             "H-H |", "|---|---|---|---|---|---|"]
    for g, t in r["groups"].items():
        for b in BEHAVIOURS:
            hh = f"{t[b]['hh']:g}%" if t[b].get("hh") is not None else "unknown"
            lines.append(f"| {g} | {', '.join(map(str, t['seeds']))} | {LABELS[b]} | "
                         f"{t[b]['mean']:.2f}% | {t[b]['std']:.2f}% | {hh} |")
    return "\n".join(lines) + "\n"


def _noise(r: dict[str, Any]) -> str:
    n = r["noise"]
    if len(n["levels"]) < 2:
        return "## Noise\n\nNo noisy runs in this evaluation.\n"
    head = "| error level | " + " | ".join(LABELS[b] for b in BEHAVIOURS) + \
        " | MG error | GTI error |"
    lines = ["## Noise: time in each behaviour against the error level (mean over scenarios)\n",
             head, "|---" * (len(BEHAVIOURS) + 3) + "|"]
    if r.get("noise_not_applied"):
        lines[0] += (f"Scenarios whose head pose comes from a tracker's export "
                     f"({', '.join(r['noise_not_applied'])}) take the noise on their part "
                     "markers only: the noise is added to markers, and they have no head "
                     "markers.\n")
    for i, lv in enumerate(n["levels"]):
        cells = [f"{n[b]['mean'][i]:.2f}% ± {n[b]['std'][i]:.2f}" for b in BEHAVIOURS]
        errs = [f"{100 * n[b]['error'][i]:+.1f}%" for b in ("mutual_gaze",
                                                             "gaze_toward_instructor")]
        lines.append(f"| {100 * lv:g}% | " + " | ".join(cells + errs) + " |")
    return "\n".join(lines) + "\n"


def _fits(r: dict[str, Any]) -> str:
    if not r["fits"]:
        return ""
    lines = ["## Fits of the error against the inverse SNR (x = N/S)\n",
             "| behaviour | fit | coefficients (c0 + c1 x + c2 x²) | R² | adjusted R² |",
             "|---|---|---|---|---|"]
    for b, f in r["fits"].items():
        for kind in ("linear", "quadratic"):
            c = ", ".join(f"{v:+.4f}" for v in f[kind]["coefficients"])
            lines.append(f"| {LABELS[b]} | {kind} | {c} | {f[kind]['r2']:.4f} | "
                         f"{f[kind]['adjusted_r2']:.4f} |")
    lines.append("\nA quadratic always has an R² at least the linear one's (it contains it); "
                 "the adjusted R² decides which fits better.\n")
    return "\n".join(lines)


def _differences(r: dict[str, Any], cfg: EvaluationConfig) -> str:
    t = r["table1"]
    lines = ["## Where the results differ from the paper's\n"]
    for b in BEHAVIOURS:
        row = t[b]
        d_paper = row["mean"] - row["paper_mean"]
        text = (f"- **{LABELS[b]}**: {row['mean']:.2f}% ± {row['std']:.2f} against the paper's "
                f"{row['paper_mean']:g}% ± {row['paper_std']:g} ({d_paper:+.2f} points")
        if row.get("hh") is not None:
            text += f"; {row['mean'] - row['hh']:+.2f} points from the H-H {row['hh']:g}%"
        ratio = row["std"] / row["paper_std"] if row["paper_std"] else float("nan")
        lines.append(text + f"; s.d. {ratio:.2f}× the paper's).")
    for b, f in r["findings"].items():
        claim = ("grows more slowly than the input error at every level"
                 if f["slower_at_every_level"] else
                 "does NOT grow more slowly than the input error at every level")
        rej = (f", rejection below {100 * cfg.goals.rejection_below:g}%: {_rejection(f)}"
               if "rejection" in f else "")
        lines.append(f"- **noise, {LABELS[b]}**: the error {claim} (worst "
                     f"{f['worst_ratio']:.2f} of the input error, at "
                     f"{100 * f['worst_level']:g}%; over the sweep {f['growth']:.3f}{rej}); "
                     "the paper: it grows much more slowly, with excellent rejection below "
                     "25%.")
    lines += _trend(r)
    for b, f in r["fits"].items():
        lines.append(f"- **fit, {LABELS[b]}**: {f['better']} fits better (adjusted R² "
                     f"{f['linear']['adjusted_r2']:.3f} linear, "
                     f"{f['quadratic']['adjusted_r2']:.3f} quadratic); the paper: quadratic.")
    missed = [g for g in r["goals"] if not g["met"]]
    lines.append(f"- Goals missed: {len(missed)} of {len(r['goals'])} (below).\n")
    return "\n".join(lines)


def _rejection(found: dict[str, Any]) -> str:
    if "rejection_slope" not in found:
        return f"{found['rejection']:.3f} of the input error reaches it (one level: no slope)"
    return (f"{found['rejection_slope']:.3f} ± {found['rejection_slope_se']:.3f} of the input "
            f"error reaches it (slope; largest single level {found['rejection']:.3f})")


def _trend(r: dict[str, Any]) -> list[str]:
    """Whether each behaviour falls with the noise, as the paper's Fig. 5 shows."""
    n = r["noise"]
    if len(n["levels"]) < 3:
        return []
    out = []
    for b in BEHAVIOURS:
        m = np.asarray(n[b]["mean"])
        rises = np.flatnonzero(np.diff(m) > 0.5)  # more than half a point up between levels
        shape = ("falls with the error level" if not rises.size else
                 f"is not monotone: it rises between {100 * n['levels'][rises[0]]:g}% and "
                 f"{100 * n['levels'][rises[0] + 1]:g}% ({m[rises[0]]:.1f}% to "
                 f"{m[rises[0] + 1]:.1f}%)")
        out.append(f"- **Fig. 5, {LABELS[b]}**: {m[0]:.1f}% noise-free, {m[-1]:.1f}% at "
                   f"{100 * n['levels'][-1]:g}%; it {shape}; the paper: it falls, roughly "
                   "quadratically.")
    return out


def _goals(r: dict[str, Any]) -> str:
    lines = ["## Goals\n", "| goal | measured | met |", "|---|---|---|"]
    lines += [f"| {g['goal']} | {g['measured']} | {'yes' if g['met'] else '**no**'} |"
              for g in r["goals"]]
    return "\n".join(lines) + "\n"


def _calibration(r: dict[str, Any]) -> str:
    c = r["calibration"]
    state = ("were calibrated, on the calibration seeds only" if c["calibrated"] else
             "were not calibrated against measured behaviour figures (the protocol's record)")
    overlap = ("none" if c["disjoint"] else
               f"**{', '.join(map(str, c['reported_overlaps_calibration']))}**")
    used = c["seeds_run"]
    return ("## Calibration protocol\n\n"
            f"From `{c['config']}`: the controller's parameters {state}.\n\n"
            f"- calibration seeds (may be tuned on): {_seeds(c['calibration_seeds'])}\n"
            f"- reported seeds (this report): {', '.join(map(str, used['reported']))}\n"
            f"- held-out seeds (checks only): {', '.join(map(str, c['heldout_seeds']))}"
            f" (run here: {', '.join(map(str, used['heldout'])) or 'no'})\n"
            f"- reported seeds that are also calibration seeds: {overlap}\n")


def _seeds(seeds: list[int]) -> str:
    return ", ".join(map(str, seeds)) or "none"


def _figures(r: dict[str, Any]) -> str:
    graph = r.get("graph", "")
    drawn = graph.endswith(".svg")
    swarm = ("## The swarm\n\nEvery actor of the gaze config the runs started, its group, "
             "rate and topics (`eica graph`): " + (f"\n\n![the gaze swarm]({graph})\n"
                                                    if drawn else f"{graph}.\n"))
    if not r["figures"]:
        return swarm
    return (swarm + "\n## Figures\n\nEach at 300 dpi, and as a vector PDF of the same name "
            "beside it (for a paper).\n\n" + "\n".join(f"![{f}]({f})" for f in r["figures"])
            + "\n")


def _definitions(r: dict[str, Any]) -> str:
    return "## Definitions\n\n" + "\n".join(f"- {k}: {v}" for k, v in
                                            r["definitions"].items()) + "\n"


def _plain(value: Any) -> Any:
    """JSON-ready: numpy scalars and arrays as Python values, NaN as null."""
    return plain(value, _json_leaf)


def _json_leaf(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return _json_leaf(value.item())
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
