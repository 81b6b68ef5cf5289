"""The paper's evaluation (§III–IV), reproduced by one command: `eica evaluate`.

Runs the full gaze swarm on the reported scenarios, noise-free and at every noise level, in
parallel; computes the behaviour figures from what the robot did; writes Table I, the
figures and `results.json` into a report folder, with the calibration protocol stated.
"""

from __future__ import annotations

import importlib as _importlib
import typing as _typing

from actors.evaluation.config import (
    BEHAVIOURS,
    EvaluationConfig,
    load_evaluation_config,
)
from actors.evaluation.errors import EvaluationError
from actors.evaluation.evaluate import Evaluation, Plan, evaluate, run_specs
from actors.evaluation.measure import run_metrics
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

if _typing.TYPE_CHECKING:
    from actors.evaluation.report import render, write_report

# The report's names load on first use (PEP 562): it imports matplotlib (~1 s), which
# `eica evaluate` needs only once its runs are done, and a worker never.
_LAZY = {"render": "report", "write_report": "report"}


def __getattr__(name: str) -> _typing.Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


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
