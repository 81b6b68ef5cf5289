"""The evaluation's errors, under the runtime's root `EicaError`.

    EicaError
    ├── ConfigError        (eica_async) configs/evaluation.toml is wrong (file, key, expected)
    └── EvaluationError    the evaluation cannot be done or summarised as asked
"""

from __future__ import annotations

from eica_async import EicaError


class EvaluationError(EicaError):
    """An evaluation that cannot be run or summarised (no runs, a failed run, bad input)."""
