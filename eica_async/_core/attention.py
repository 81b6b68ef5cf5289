"""Attentionality: how often an actor checks its inputs.

period = base period / attentionality, clamped to [min_period, max_period];
attentionality 0 means dormant. Deadlines are absolute (anchor + k × period,
computed, never accumulated, so they do not drift), and a step that runs past
its next deadline skips the ticks it missed instead of bursting to catch up;
both are counted.
"""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(slots=True)
class Ticking:
    """One actor's schedule: its rate and where it is on its deadline grid."""

    base_period: float
    attentionality: float
    min_period: float
    max_period: float
    next_deadline: float = 0.0
    last_tick: float | None = None
    anchor: float | None = None
    k: int = 0
    ticks: int = 0
    overruns: int = 0       # steps that ran past their next deadline
    skipped: int = 0        # ticks those overruns cost
    generation: int = 0     # bumped on every reschedule; stale heap entries carry an old one
    #: derived from the attentionality; kept so the hot path does not recompute it
    period_s: float | None = None

    def __post_init__(self) -> None:
        self.period_s = self._compute_period()

    def period(self) -> float | None:
        return self.period_s

    def _compute_period(self) -> float | None:
        if self.attentionality <= 0.0:
            return None
        raw = self.base_period / self.attentionality
        return min(max(raw, self.min_period), self.max_period)

    def set_attentionality(self, value: float, now: float) -> None:
        """Apply at once: the next tick is one new period after the last, or now."""
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(f"attentionality must be finite and >= 0, got {value!r}")
        self.attentionality = value
        self.period_s = self._compute_period()
        self.generation += 1
        if self.period_s is not None:
            due = now if self.last_tick is None else max(now, self.last_tick + self.period_s)
            self.anchor, self.k, self.next_deadline = due, 0, due

    def after_step(self, deadline: float, now: float) -> None:
        """Advance the grid from the deadline just served, skipping what ``now`` has passed."""
        self.ticks += 1
        self.last_tick = deadline
        period = self.period_s
        if period is None:
            return
        if self.anchor is None:
            self.anchor, self.k = deadline, 0
        self.k += 1
        nxt = self.anchor + self.k * period
        if nxt <= now:
            self._skip(now, period)
        else:
            self.next_deadline = nxt

    def _skip(self, now: float, period: float) -> None:
        assert self.anchor is not None
        missed = math.floor((now - (self.anchor + self.k * period)) / period) + 1
        self.overruns += 1
        self.skipped += missed
        self.k += missed
        if self.anchor + self.k * period <= now:  # float rounding at exact multiples
            self.k += 1
        self.next_deadline = self.anchor + self.k * period

    def rate_hz(self) -> float:
        return 0.0 if self.period_s is None else 1.0 / self.period_s
