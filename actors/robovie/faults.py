"""Fault injection for the simulated servo line: what to inject (config), the seeded dice,
the truth log.

The link injects drops and corruptions, the servo line injects late answers (time-outs)
and hardware errors (overload, overheating). Every injected fault is written to a
``FaultLog`` as ground truth, so tests can check that the ``LineMaster`` detected
each one within the line cycle it happened in.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eica_async import ConfigError


class InjectedKind(enum.Enum):
    DROP = "drop"
    CORRUPT = "corrupt"
    TIMEOUT = "timeout"
    OVERLOAD = "overload"
    OVERHEAT = "overheat"


@dataclass(frozen=True, slots=True)
class FaultConfig:
    """Probabilities of each fault (0 disables it); see ``configs/robovie2.toml``."""

    drop_p: float = 0.0
    corrupt_p: float = 0.0
    corrupt_bits: int = 1
    timeout_p: float = 0.0
    overload_p: float = 0.0
    overheat_p: float = 0.0

    @property
    def link_faults(self) -> bool:
        return self.drop_p > 0.0 or self.corrupt_p > 0.0

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], file: str = "<memory>") -> FaultConfig:
        known = {"drop_p", "corrupt_p", "corrupt_bits", "timeout_p", "overload_p", "overheat_p"}
        for key in d:
            if key not in known:
                raise ConfigError(file, f"servo_line.faults.{key}", f"one of {sorted(known)}", key)
        probs: dict[str, float] = {}
        for key in sorted(known - {"corrupt_bits"}):
            v = d.get(key, 0.0)
            bad = isinstance(v, bool) or not isinstance(v, int | float)
            if bad or not math.isfinite(v) or not 0.0 <= v <= 1.0:
                raise ConfigError(file, f"servo_line.faults.{key}", "a probability in [0, 1]", v)
            probs[key] = float(v)
        bits = d.get("corrupt_bits", 1)
        # CRC-16 (x+1)(x^15+x+1) catches every 1-, 2- and 3-bit error in packets < 4 KiB;
        # more flips could slip through, which would make detection a matter of luck.
        if isinstance(bits, bool) or not isinstance(bits, int) or not 1 <= bits <= 3:
            raise ConfigError(file, "servo_line.faults.corrupt_bits", "an integer in [1, 3]", bits)
        return cls(corrupt_bits=bits, **probs)


class Injects:
    """A part of the simulated line that injects faults: ``faults`` may be replaced at any
    time, and the part then arms what the new config needs (``_arm``)."""

    _faults: FaultConfig

    @property
    def faults(self) -> FaultConfig:
        return self._faults

    @faults.setter
    def faults(self, faults: FaultConfig) -> None:
        self._faults = faults
        self._arm(faults)

    def _arm(self, faults: FaultConfig) -> None:
        """Install or remove the per-packet hooks ``faults`` needs."""


@dataclass(frozen=True, slots=True)
class InjectedFault:
    t: float
    kind: InjectedKind
    servo_ids: tuple[int, ...]  # servos the fault concerns (all addressees for a lost broadcast)
    detail: str = ""


@dataclass(slots=True)
class FaultLog:
    """Ground truth of injected faults, in order."""

    events: list[InjectedFault] = field(default_factory=list)

    def add(self, fault: InjectedFault) -> None:
        self.events.append(fault)

    def between(self, t0: float, t1: float) -> list[InjectedFault]:
        return [e for e in self.events if t0 <= e.t <= t1]


class Dice:
    """Seeded uniform draws, pre-drawn in blocks: a numpy call per draw costs ~1 µs."""

    _BLOCK = 4096

    def __init__(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._buf: list[float] = []
        self._i = 0

    def __call__(self) -> float:
        if self._i >= len(self._buf):
            self._buf = self._rng.random(self._BLOCK).tolist()
            self._i = 0
        self._i += 1
        return self._buf[self._i - 1]

    def integers(self, n: int) -> int:
        return int(self() * n) % n
