"""Attentionality: how often an actor checks its inputs.

period = base period / attentionality, clamped to [min_period, max_period];
attentionality 0 means dormant. Deadlines are absolute (anchor + k × period,
computed, never accumulated, so they do not drift), and a step that runs past
its next deadline skips the ticks it missed instead of bursting to catch up;
both are counted.

In real time a node may round its timer wake-ups up onto a grid of ``slack``
seconds (``slot_of``; decision 0217), so that the ticks of many actors due within
one slot run in one wake-up of the loop. A tick the slack delays is on time: only
ticks whose slot had passed when the previous step ended are skipped. An actor that
serves several ticks with one step (``Actor.one_step_per_slot``) takes all its ticks
of a slot at once (``take_slot``); they are served ticks, not skipped ones.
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
    #: ticks skipped just before ``next_deadline`` (``due`` lists them for a catch-up)
    missed: int = 0
    #: ticks ``take_slot`` passed over just before ``next_deadline``, served by its step
    taken: int = 0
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
        self.missed = self.taken = 0

    def take_slot(self, slack: float) -> list[float]:
        """The ticks due in ``next_deadline``'s slot (of ``slack`` > 0 seconds) from it on,
        oldest first, for one step to serve: ``next_deadline`` moves on to the last, and
        the ones passed over are counted as ticks here (``due`` lists them)."""
        first = self.next_deadline
        period = self.period_s
        if period is None:
            return [first]
        if self.anchor is None:
            self.anchor, self.k = first, 0
        anchor, k, n = self.anchor, self.k, slot_index(first, slack)
        ticks = [first]
        while slot_index(nxt := anchor + (k + len(ticks)) * period, slack) == n:
            ticks.append(nxt)
        taken = len(ticks) - 1
        self.k, self.next_deadline = k + taken, ticks[-1]
        self.taken = taken
        self.ticks += taken
        return ticks

    def after_step(self, deadline: float, now: float, due_until: float = -math.inf
                   ) -> float | None:
        """Advance the grid from the deadline just served, skipping what ``now`` has passed;
        the next deadline (None when dormant).

        A next tick at or before ``due_until`` (the end of the slot being served, under a
        timer slack) is due in this same wake-up, not missed."""
        self.ticks += 1
        self.last_tick = deadline
        self.taken = 0
        period = self.period_s
        if period is None:
            return None
        anchor = self.anchor
        if anchor is None:
            anchor = self.anchor = deadline
            self.k = 0
        k = self.k = self.k + 1
        nxt = anchor + k * period
        if nxt <= now and nxt > due_until:
            return self._skip(now, period)
        self.next_deadline = nxt
        self.missed = 0
        return nxt

    def _skip(self, now: float, period: float) -> float:
        assert self.anchor is not None
        missed = math.floor((now - (self.anchor + self.k * period)) / period) + 1
        self.overruns += 1
        self.skipped += missed
        self.k += missed
        if self.anchor + self.k * period <= now:  # float rounding at exact multiples
            self.k += 1
            missed += 1
        self.missed = missed
        self.next_deadline = self.anchor + self.k * period
        return self.next_deadline

    def due(self) -> list[float]:
        """The deadlines the step now running serves: the ticks skipped just before it
        (a late loop, an overrun), then those of its slot it took (``take_slot``), oldest
        first, then its own (``last_tick``). A source that must not lose samples (the
        scenario player) publishes one for each."""
        if self.last_tick is None:
            return []
        before = self.missed + self.taken
        if not before or self.anchor is None or self.period_s is None:
            return [self.last_tick]
        a, p, k = self.anchor, self.period_s, self.k
        return [*(a + (k - m) * p for m in range(before, 0, -1)), self.last_tick]

    def rate_hz(self) -> float:
        return 0.0 if self.period_s is None else 1.0 / self.period_s


def slot_of(deadline: float, slack: float) -> float:
    """When a timer for ``deadline`` wakes under ``slack``: the deadline rounded up onto the
    grid of ``slack`` seconds from the clock's origin (0 on its time line), so every node
    of one launch, sharing that origin, shares the grid. ``slack`` 0: the deadline itself.
    A deadline a hair past a grid line (float rounding of ``anchor + k * period``) stays
    on it rather than waiting a whole slot more."""
    if slack <= 0.0:
        return deadline
    return slot_index(deadline, slack) * slack


def slot_index(deadline: float, slack: float) -> int:
    """The number of the slot (of ``slack`` > 0 seconds) whose timer serves ``deadline``."""
    return math.ceil(deadline / slack - 1e-9)


def slot_floor(t: float, slack: float) -> float:
    """The last grid line at or before ``t`` (``t`` itself without slack): a tick whose
    slot is at or before it woke late."""
    if slack <= 0.0:
        return t
    return math.floor(t / slack + 1e-9) * slack
