"""What a run put on the bus, decoded: per topic, the head pose series, the plans' bids.

The same view serves a recording (``eica view``), a replay's outputs (the
replay-driven tests) and the behaviour figures, so all three read a run the
same way: from its messages, never from the controller's internals.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import Any

import numpy as np

from eica_async import Codec, IntegratorTrace, Message, MessageRegistry
from eica_async.record import Entry, decode_entries

#: the robot's head pose: Robot-Head's percept (its one source); recordings made before
#: the executer stopped publishing one have it on ``state/head_pose``
ROBOT_HEAD = "percept/robot_head"
OLD_ROBOT_HEAD = "state/head_pose"
HUMAN_HEAD = "percept/human_head"


@dataclasses.dataclass(frozen=True, slots=True, eq=False)
class HeadSeries:
    """A head's valid poses over time (bus time, s): positions and unit lines of sight."""

    t: np.ndarray          # (N,)
    position: np.ndarray   # (N, 3)
    direction: np.ndarray  # (N, 3)

    def __len__(self) -> int:
        return len(self.t)


@dataclasses.dataclass(frozen=True, slots=True, eq=False)
class PlanSeries:
    """The plans' intentionality on one channel at each integrator cycle, and the winner."""

    t: np.ndarray                      # (M,)
    intentionality: dict[str, np.ndarray]  # plan -> (M,), NaN where the plan did not bid
    winner: tuple[str, ...]            # (M,) "" when no plan won


class RunMessages:
    """A run's messages decoded and grouped by topic (the key without ``eica/<robot>/``)."""

    def __init__(self, pairs: Iterable[tuple[Entry, Message]]) -> None:
        self.by_topic: dict[str, list[tuple[float, Message]]] = {}
        self.robot = ""
        for e, m in pairs:
            _, robot, topic = e.key.split("/", 2)
            self.robot = robot
            self.by_topic.setdefault(topic, []).append((e.t_ns / 1e9, m))

    @classmethod
    def from_entries(cls, entries: list[Entry], path: str = "<run>",
                     codec: Codec | None = None) -> RunMessages:
        codec = codec or Codec(MessageRegistry.with_plugins())
        return cls(decode_entries(entries, codec, path))

    def topics(self) -> list[str]:
        return sorted(self.by_topic)

    def messages(self, topic: str) -> list[Message]:
        return [m for _, m in self.by_topic.get(topic, [])]

    def counts(self) -> dict[str, int]:
        return {k: len(v) for k, v in sorted(self.by_topic.items())}

    def head(self, topic: str = ROBOT_HEAD) -> HeadSeries:
        """The valid ``HeadPose`` messages of ``topic`` (their own stamps)."""
        if topic == ROBOT_HEAD and topic not in self.by_topic:
            topic = OLD_ROBOT_HEAD
        rows = [m for _, m in self.by_topic.get(topic, []) if _is_valid_pose(m)]
        t = np.array([float(getattr(m, "stamp", 0.0)) for m in rows])
        pos = np.array([getattr(m, "position", ()) for m in rows], dtype=float).reshape(-1, 3)
        d = np.array([getattr(m, "direction", ()) for m in rows], dtype=float).reshape(-1, 3)
        return HeadSeries(t, pos, d)

    def plans(self, channel: str = "head") -> PlanSeries:
        """The integrator's traces on ``channel``: every plan's intentionality per cycle."""
        traces = [m for _, m in self.by_topic.get(f"trace/{channel}", [])
                  if isinstance(m, IntegratorTrace)]
        names = sorted({e.source for tr in traces for e in tr.entries})
        series = {n: np.full(len(traces), np.nan) for n in names}
        for i, tr in enumerate(traces):
            for e in tr.entries:
                series[e.source][i] = e.intentionality
        return PlanSeries(np.array([tr.stamp for tr in traces]), series,
                          tuple(tr.winner for tr in traces))

    def reflexes(self) -> list[tuple[float, str, Message]]:
        """Every reflex action (time, reflex topic, message)."""
        out = [(t, topic, m) for topic, rows in self.by_topic.items()
               if topic.startswith("reflex/") for t, m in rows]
        return sorted(out, key=lambda r: r[0])


def _is_valid_pose(m: Any) -> bool:
    return bool(getattr(m, "valid", False)) and getattr(m, "direction", None) is not None
