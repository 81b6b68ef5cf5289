"""The evaluation's configuration (`configs/evaluation.toml`) as validated values.

It holds the comparison values (the human-human figures, the paper's results), the goals and
the protocol (which seeds are reported, which may be used for calibration). Nothing here is
an input of the controller.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from eica_async import ConfigError, ConfigPath, build, require

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_CONFIG = ROOT / "configs" / "evaluation.toml"
BEHAVIOURS: tuple[str, ...] = ("mutual_gaze", "gaze_toward_instructor", "mutual_attention")


@dataclass(frozen=True, slots=True)
class PaperFigure:
    mean: float
    std: float


@dataclass(frozen=True, slots=True)
class Goals:
    within_points: float
    std_fraction: float
    rejection_below: float
    rejection_tolerance: float

    def __post_init__(self) -> None:
        for key in ("within_points", "std_fraction", "rejection_below", "rejection_tolerance"):
            require(getattr(self, key) > 0, "goals", key, "a number > 0", getattr(self, key))


@dataclass(frozen=True, slots=True)
class Protocol:
    reported_seeds: tuple[int, ...]
    calibration_seeds: tuple[int, ...]
    heldout_seeds: tuple[int, ...]
    calibrated: bool


@dataclass(frozen=True, slots=True)
class _Run:
    """The file's ``[run]`` table."""

    gaze_config: ConfigPath  # relative: read from the evaluation config's folder
    scenario_config: ConfigPath
    metrics_rate_hz: float
    noise_seed_base: int
    fig3_scenario: int

    def __post_init__(self) -> None:
        require(self.metrics_rate_hz > 0, "run", "metrics_rate_hz", "a number > 0",
                self.metrics_rate_hz)


@dataclass(frozen=True, slots=True)
class _File:
    """The file's tables, as ``schema.build`` checks them (types, unknown and missing keys)."""

    run: _Run
    paper: dict[str, PaperFigure]
    goals: Goals
    protocol: Protocol
    reference: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class EvaluationConfig:
    file: str
    gaze_config: Path
    scenario_config: Path
    metrics_rate_hz: float
    noise_seed_base: int
    fig3_scenario: int
    reference: dict[str, float]  # behaviour -> H-H percent (absent: unknown)
    paper: dict[str, PaperFigure]
    goals: Goals
    protocol: Protocol


def load_evaluation_config(path: str | Path = DEFAULT_CONFIG) -> EvaluationConfig:
    """Read and validate `configs/evaluation.toml` (ConfigError names the file and key)."""
    file = str(path)
    try:
        t = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(file, "<file>", "a readable TOML file", str(exc)) from exc
    f = build(_File, t, file, "")
    _check_behaviours(f, file)
    run = f.run
    cfg = EvaluationConfig(file, Path(run.gaze_config), Path(run.scenario_config),
                           run.metrics_rate_hz, run.noise_seed_base, run.fig3_scenario,
                           f.reference, f.paper, f.goals, f.protocol)
    _check_disjoint(cfg.protocol, file)
    return cfg


def _check_behaviours(f: _File, file: str) -> None:
    """The paper's figure for every behaviour; H-H figures only for known ones."""
    for b in BEHAVIOURS:
        if b not in f.paper:
            raise ConfigError(file, f"paper.{b}", "a table {mean, std}", "missing")
    for table, keys in (("paper", f.paper), ("reference", f.reference)):
        for key in keys:
            if key not in BEHAVIOURS:
                raise ConfigError(file, f"{table}.{key}", f"one of {list(BEHAVIOURS)}", key)


def _check_disjoint(p: Protocol, file: str) -> None:
    """The honest protocol: no seed both calibrated on and reported (or held out)."""
    shared = set(p.calibration_seeds) & (set(p.reported_seeds) | set(p.heldout_seeds))
    if shared:
        raise ConfigError(file, "protocol.calibration_seeds",
                          "seeds disjoint from reported_seeds and heldout_seeds", sorted(shared))

