"""The paper's evaluation (§III–IV), reproduced by one command: `eica evaluate`.

Runs the full gaze swarm on the reported scenarios, noise-free and at every noise level, in
parallel; computes the behaviour figures from what the robot did; writes Table I, the
figures and `results.json` into a report folder, with the calibration protocol stated.
"""

from __future__ import annotations

import sys as _sys
import types as _types
import typing as _typing

from actors._lazy import lazy_names as _lazy_names

if _typing.TYPE_CHECKING:
    from actors.evaluation.config import (
        BEHAVIOURS,
        EvaluationConfig,
        load_evaluation_config,
    )
    from actors.evaluation.errors import EvaluationError
    from actors.evaluation.evaluate import Evaluation, Plan, evaluate, run_specs
    from actors.evaluation.measure import run_metrics
    from actors.evaluation.report import render, write_report
    from actors.evaluation.runs import RunResult, RunSpec, Source, truncate
    from actors.evaluation.stats import (
        Fit,
        Summary,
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
    from actors.evaluation.summary import results_json

# Every name is loaded on first use (PEP 562): `eica evaluate` imports its command module
# through this package, and starts its workers before it imports the run code (the swarm)
# or the report's matplotlib.
_LAZY = {
    **dict.fromkeys(("BEHAVIOURS", "EvaluationConfig", "load_evaluation_config"), "config"),
    "EvaluationError": "errors",
    **dict.fromkeys(("Evaluation", "Plan", "evaluate", "run_specs"), "evaluate"),
    "run_metrics": "measure",
    **dict.fromkeys(("render", "write_report"), "report"),
    **dict.fromkeys(("RunResult", "RunSpec", "Source", "truncate"), "runs"),
    **dict.fromkeys(("Fit", "Summary", "behaviour_error", "fit_polynomial", "growth_ratio",
                     "inverse_snr", "rejection", "rejection_slope", "summarize", "table1",
                     "worst_ratio"), "stats"),
    "results_json": "summary",
}


class _Package(_types.ModuleType):
    def __setattr__(self, name: str, value: object) -> None:
        # the import system binds each submodule to its name here once it is imported; the
        # package's `evaluate` stays the function, as when the names were imported eagerly
        if name == "evaluate" and isinstance(value, _types.ModuleType):
            return
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package


__getattr__ = _lazy_names(__name__, _LAZY, globals())


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "BEHAVIOURS",
    "Evaluation",
    "EvaluationConfig",
    "EvaluationError",
    "Fit",
    "Plan",
    "RunResult",
    "RunSpec",
    "Source",
    "Summary",
    "behaviour_error",
    "evaluate",
    "fit_polynomial",
    "growth_ratio",
    "inverse_snr",
    "load_evaluation_config",
    "rejection",
    "rejection_slope",
    "render",
    "results_json",
    "run_metrics",
    "run_specs",
    "summarize",
    "table1",
    "truncate",
    "worst_ratio",
    "write_report",
]
