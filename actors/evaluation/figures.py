"""The paper's figures, each as a 300 dpi PNG and a vector PDF (matplotlib, Agg: no display).

    fig3_intentionality             Fig. 3: the four motor plans' intentionality over one run,
                                    the mute threshold, and which plan drove the head
    fig5_behaviour_vs_noise         Fig. 5: time in each behaviour against the error level,
                                    with the H-H values and the paper's Table I
    fig6_mutual_gaze_error          Fig. 6: mutual-gaze error against the error level
    fig7_gaze_toward_instructor_error   Fig. 7: the same for gaze toward the instructor
    fig8_mutual_gaze_fits           Fig. 8: linear and quadratic fits, with their equations

The H-H and paper values drawn are the evaluation config's comparison values: the report
draws them; the controller never reads them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backends.backend_agg import RendererAgg
from matplotlib.font_manager import FontProperties

from actors.evaluation.runs import RunResult
from actors.evaluation.stats import Fit

LABELS = {"mutual_gaze": "mutual gaze", "gaze_toward_instructor": "gaze toward instructor",
          "mutual_attention": "mutual attention"}
FIG3 = "fig3_intentionality"
FIG5 = "fig5_behaviour_vs_noise"
FIG6 = "fig6_mutual_gaze_error"
FIG7 = "fig7_gaze_toward_instructor_error"
FIG8 = "fig8_mutual_gaze_fits"
ALL = (FIG3, FIG5, FIG6, FIG7, FIG8)
DPI = 300  # print resolution; the PDF is vector and needs none

#: the error level as the paper defines it (§III), said on every figure that uses it
ERROR_LEVEL = "error level (%): mean |noise| as a percentage of the mean |raw marker signal|"
COLOURS = {"mutual_gaze": "C0", "gaze_toward_instructor": "C1", "mutual_attention": "C2"}


def write_figures(out: Path, results: dict[str, Any], fig3_run: RunResult | None) -> list[str]:
    """Write every figure the data allows into `out`: the PNG names (each has a PDF of the
    same stem beside it). Figures of an earlier report the data no longer allows are
    removed, so the folder never shows a figure of other runs."""
    written: list[str] = []
    mark = _partial_mark(results)
    if fig3_run is not None and fig3_run.intentionality:
        fig3 = out / FIG3
        if (not mark and _AHEAD.pop(fig3, None) == _shown(fig3_run)
                and fig3.with_suffix(".png").is_file() and fig3.with_suffix(".pdf").is_file()):
            written.append(fig3.with_suffix(".png").name)  # drawn ahead, of this very run
        else:
            written.append(_fig3(fig3, fig3_run, mark))
    noise = results["noise"]
    if len(noise["levels"]) > 1:
        written.append(_fig5(out / FIG5, noise, results["table1"], mark))
        for b, name in (("mutual_gaze", FIG6), ("gaze_toward_instructor", FIG7)):
            if "error" in noise[b]:
                written.append(_fig_error(out / name, noise, results["table1"], b, mark))
    fits = results["fits"].get("mutual_gaze")
    if fits is not None:
        written.append(_fig8(out / FIG8, noise, results["table1"], fits, mark))
    for stem in ALL:
        if f"{stem}.png" not in written:
            for suffix in (".png", ".pdf"):
                (out / f"{stem}{suffix}").unlink(missing_ok=True)
    return written


#: Fig. 3 drawn ahead (`draw_fig3_ahead`), by file stem: what identifies the run it shows
_AHEAD: dict[Path, tuple[Any, ...]] = {}


def draw_fig3_ahead(out: Path, run: RunResult) -> None:
    """Draw Fig. 3 of ``run`` into ``out`` now, while the last runs go on (on a core that
    would idle): the report then keeps it rather than drawing it again, unless the report
    turns out partial (its figures are marked so)."""
    if run.intentionality:
        out.mkdir(parents=True, exist_ok=True)
        _fig3(out / FIG3, run, "")
        _AHEAD[out / FIG3] = _shown(run)


def _shown(run: RunResult) -> tuple[Any, ...]:
    return (run.source, run.level, run.scenario, run.robot_s, run.pose_samples, run.drivers,
            run.mute_threshold)


def _partial_mark(results: dict[str, Any]) -> str:
    if not results.get("partial"):
        return ""
    return f"PARTIAL: {results['n_runs']} of {results['n_planned']} runs"


CAPTION_PT = 7


def wrapped(fig: Any, text: str, x: float, size: float, dpi: float = DPI) -> str:
    """``text`` broken into lines that fit the figure from ``x`` (a fraction of its width) to
    its right edge, where ``wrap=True`` breaks it at ``dpi``: each line the most words whose
    rendered width fits. Measured once and by bisection (a line only grows with its words):
    ``wrap=True`` measures every prefix of every line on each draw (layout, PNG, PDF), most
    of a figure's drawing time (docs/decisions/0177). The PDF gets the PNG's lines."""
    # a 1x1 canvas: text metrics depend on the dpi only
    renderer: Any = RendererAgg(1, 1, dpi)  # type: ignore[no-untyped-call]
    prop = FontProperties(size=size)
    width = fig.get_figwidth() * dpi
    room = width - x * width

    def fits(words: list[str]) -> bool:
        measured, _, _ = renderer.get_text_width_height_descent(" ".join(words), prop, False)
        return bool(math.ceil(measured) <= room)

    lines: list[str] = []
    for paragraph in text.split("\n"):
        words = paragraph.split(" ")
        while words:
            lo, hi = 1, len(words)  # a line holds at least one word
            while lo < hi:
                mid = (lo + hi + 1) // 2
                lo, hi = (mid, hi) if fits(words[:mid]) else (lo, mid - 1)
            lines.append(" ".join(words[:lo]))
            words = words[lo:]
    return "\n".join(lines)


def _save(fig: Any, stem: Path, caption: str, mark: str) -> str:
    if mark:
        fig.text(0.99, 0.99, mark, ha="right", va="top", color="red", fontsize=9,
                 fontweight="bold")
    if caption:
        # rotation_mode "anchor": what matplotlib's own wrapping sets on the text
        fig.text(0.01, 0.005, wrapped(fig, caption, 0.01, CAPTION_PT), ha="left", va="bottom",
                 fontsize=CAPTION_PT, rotation_mode="anchor")
    fig.tight_layout(rect=(0, 0.06 if caption else 0, 1, 0.97 if mark else 1))
    # zlib's fastest level: the same pixels, a third of the encoding time (~1 s for Fig. 3
    # at 300 dpi), a file ~1.4x larger
    fig.savefig(stem.with_suffix(".png"), dpi=DPI, pil_kwargs={"compress_level": 1})
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
    return stem.with_suffix(".png").name


def driving_spans(times: np.ndarray, drivers: tuple[str, ...]) -> list[tuple[str, float, float]]:
    """(plan, start, end) for each stretch of time one plan drove the head (from the
    integrator's traces; "" = none did, every plan muted or silent)."""
    spans: list[tuple[str, float, float]] = []
    if len(times) == 0:
        return spans
    start, who = float(times[0]), drivers[0]
    for t, d in zip(times[1:], drivers[1:], strict=True):
        if d != who:
            spans.append((who, start, float(t)))
            start, who = float(t), d
    end = float(times[-1]) + (float(times[-1] - times[-2]) if len(times) > 1 else 0.0)
    spans.append((who, start, end))
    return spans


def _fig3(stem: Path, run: RunResult, mark: str) -> str:
    assert run.plan_times is not None and run.intentionality is not None
    plans = sorted(run.intentionality)
    colours = {p: f"C{i}" for i, p in enumerate(plans)}
    # one panel per plan (a plan near zero is not hidden under the others), and a strip of
    # which plan drove the head
    fig, axes = plt.subplots(len(plans) + 1, 1, sharex=True, figsize=(9, 1.5 * len(plans) + 1.6),
                             gridspec_kw={"height_ratios": [3] * len(plans) + [1]})
    t = run.plan_times
    spans = driving_spans(t, run.drivers) if run.drivers is not None else []
    for ax, p in zip(axes, plans, strict=False):
        ax.plot(t, run.intentionality[p], color=colours[p], lw=1.0)
        for who, a, b in spans:
            if who == p:
                ax.axvspan(a, b, color=colours[p], alpha=0.15, lw=0)
        if run.mute_threshold is not None:
            ax.axhline(run.mute_threshold, color="k", ls="--", lw=0.8)
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(p, rotation=0, ha="right", va="center", fontsize=9)
        ax.grid(alpha=0.3)
    strip = axes[-1]
    for who, a, b in spans:
        strip.axvspan(a, b, color=colours.get(who, "white"), lw=0)
    strip.set_yticks([])
    strip.set_ylabel("drives\nthe head", rotation=0, ha="right", va="center", fontsize=9)
    strip.set_xlabel("time (s)")
    axes[0].set_title(f"Fig. 3: the motor plans' intentionality, {run.scenario} (noise-free)")
    threshold = ("" if run.mute_threshold is None else
                 f"Dashed: the integrator's mute threshold ({run.mute_threshold:g}): a plan "
                 "below it is muted. ")
    band = ("Shaded, and the bottom strip in the panels' colours: the plan that drove the "
            "head (the integrator's selection; white: none)." if spans else
            "(Which plan drove the head was not recorded for this run.)")
    return _save(fig, stem, f"Intentionality of each plan, one panel each. {threshold}{band}",
                 mark)


def _n_scenarios(noise: dict[str, Any]) -> str:
    n = noise.get("mutual_gaze", {}).get("n")
    if not n:
        return "scenarios"
    return f"{min(n)} scenarios" if min(n) == max(n) else f"{min(n)}-{max(n)} scenarios"


def _fig5(stem: Path, noise: dict[str, Any], table: dict[str, Any], mark: str) -> str:
    fig, ax = plt.subplots(figsize=(10, 4.8))
    x = 100 * np.asarray(noise["levels"])
    for b, label in LABELS.items():
        c = COLOURS[b]
        ax.errorbar(x, noise[b]["mean"], yerr=noise[b]["std"], marker="o", ms=3, capsize=2,
                    color=c, label=f"{label} (simulation)")
        row = table.get(b, {})
        if row.get("hh") is not None:
            ax.axhline(row["hh"], color=c, ls="--", lw=0.9, label=f"{label}: H-H {row['hh']:g}%")
        if row.get("paper_mean") is not None:
            ax.plot([0], [row["paper_mean"]], marker="*", ms=10, color=c, ls="none",
                    markeredgecolor="k", label=f"{label}: paper, noise-free "
                                               f"{row['paper_mean']:g}%")
    ax.set(xlabel=ERROR_LEVEL, ylabel="time in behaviour (%)",
           title="Fig. 5: effect of the error level on the robot's behaviour")
    ax.xaxis.label.set_fontsize(8)
    # beside the axes, not over the curves (which fill the whole range)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.grid(alpha=0.3)
    return _save(fig, stem, f"Mean ± s.d. over {_n_scenarios(noise)} per level. Dashed: the "
                 "human-human values (mutual attention: unknown); stars: the paper's "
                 "simulation (Table I, noise-free).", mark)


def _fig_error(stem: Path, noise: dict[str, Any], table: dict[str, Any], b: str,
               mark: str) -> str:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    x = 100 * np.asarray(noise["levels"])
    hh = float(table[b]["hh"])
    # the error is (mean - H-H) / H-H: its spread over scenarios is the behaviour's s.d. / H-H
    ax.errorbar(x, 100 * np.asarray(noise[b]["error"]), yerr=100 * np.asarray(noise[b]["std"]) / hh,
                marker="o", ms=3, capsize=2, color=COLOURS[b], label=f"{LABELS[b]} error")
    ax.plot(x, x, ls="--", color="grey", label="± the input error (the error level itself)")
    ax.plot(x, -x, ls="--", color="grey")
    ax.axhline(0.0, color="k", lw=0.6)
    number = 6 if b == "mutual_gaze" else 7
    ax.set(xlabel=ERROR_LEVEL, ylabel=f"{LABELS[b]} error (%): (mean − H-H) / H-H",
           title=f"Fig. {number}: effect of the error level on the {LABELS[b]} error")
    ax.xaxis.label.set_fontsize(8)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, stem, f"Error against the H-H value {hh:g}%, mean over "
                 f"{_n_scenarios(noise)}; bars: ± s.d. over scenarios / H-H.", mark)


def equation(coefficients: tuple[float, ...] | list[float], scale: float = 100.0) -> str:
    """A fit's equation as plotted: y (%) against x, the coefficients times ``scale``."""
    terms = [f"{scale * coefficients[0]:.2f}".replace("-", "−")]
    for k, c in enumerate(coefficients[1:], start=1):
        power = "x" if k == 1 else f"x{'²³'[k - 2] if k <= 3 else f'^{k}'}"
        sign = "−" if c < 0 else "+"
        terms.append(f"{sign} {abs(scale * c):.2f}{power}")
    return "y = " + " ".join(terms)


def _fig8(stem: Path, noise: dict[str, Any], table: dict[str, Any], fits: dict[str, Any],
          mark: str) -> str:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    x = np.asarray(noise["inverse_snr"])
    hh = float(table["mutual_gaze"]["hh"])
    ax.errorbar(x, 100 * np.asarray(noise["mutual_gaze"]["error"]),
                yerr=100 * np.asarray(noise["mutual_gaze"]["std"]) / hh, fmt="o", ms=4,
                capsize=2, color=COLOURS["mutual_gaze"], label="mutual-gaze error (± s.d.)")
    xs = np.linspace(0.0, float(x.max()), 200)
    for kind, style in (("linear", "-"), ("quadratic", "--")):
        f = fits[kind]
        fit = Fit(f["degree"], tuple(f["coefficients"]), f["r2"], f["adjusted_r2"])
        ax.plot(xs, 100 * fit(xs), style, color="k" if kind == "linear" else "C3",
                label=f"{kind}: {equation(f['coefficients'])}, R² = {f['r2']:.3f} "
                      f"(adj. {f['adjusted_r2']:.3f})")
    ax.set(xlabel="x: inverse SNR (mean |noise| / mean |signal|)",
           ylabel="y: mutual-gaze error (%)",
           title="Fig. 8: linear and quadratic fits of the mutual-gaze error")
    ax.legend(fontsize=7.5)
    ax.grid(alpha=0.3)
    return _save(fig, stem, "Least-squares fits to the level means; y in percent, x as a "
                 "fraction.", mark)
