"""Replay-driven integration tests: a recording through a swarm, and what came out.

``replay_through(recording, config, ...)`` replays a recording's inputs
through a fresh swarm (virtual time by default) and returns a ``ReplayOutcome``:
the decoded outputs per topic, the robot's head pose series, the plans'
intentionality, the behaviour figures against the scenario, and whether the
outputs equal the recorded ones.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from actors.gaze.session import with_overrides
from actors.viewer import (
    HeadSeries,
    PlanSeries,
    RunMessages,
    behaviour_figures,
    default_tolerances,
    scenario_of,
)
from eica_async import ComponentRegistry, Message, SwarmConfig, run
from eica_async.record import Replayed, equivalent, identical, replay
from eica_async.record._sessions import diff_summary

from .golden import GOLDEN, golden_config

REGISTRY = ComponentRegistry.with_plugins()


@dataclasses.dataclass(eq=False)
class ReplayOutcome:
    replayed: Replayed
    outputs: RunMessages
    recorded: RunMessages
    config: SwarmConfig

    @property
    def identical(self) -> bool:
        return identical(self.replayed)

    def within(self, tolerance: float) -> bool:
        """Identical but for floats at most ``tolerance`` apart (``sessions.equivalent``)."""
        return equivalent(self.replayed, tolerance)

    def messages(self, topic: str) -> list[Message]:
        """The replay's decoded messages on ``topic`` (``"state/head_pose"``...)."""
        return self.outputs.messages(topic)

    @property
    def head(self) -> HeadSeries:
        return self.outputs.head()

    @property
    def plans(self) -> PlanSeries:
        return self.outputs.plans()

    def behaviour(self, run_messages: RunMessages | None = None) -> dict[str, float]:
        """Percent of time in each behaviour (the replay's, or ``run_messages``')."""
        msgs = run_messages or self.outputs
        return behaviour_figures(msgs.head(), scenario_of(self.config), default_tolerances(),
                                 self.replayed.duration_s)

    def diff(self) -> dict[str, Any]:
        return diff_summary(self.replayed)


ReplayThrough = Callable[..., ReplayOutcome]


def replay_outcome(recording: str | Path, config: SwarmConfig, *,
                   overrides: dict[str, Any] | None = None, **kwargs: Any) -> ReplayOutcome:
    cfg = with_overrides(config, overrides) if overrides else config
    result = run(lambda: replay(recording, cfg, REGISTRY, **kwargs))
    return ReplayOutcome(result, RunMessages.from_entries(result.outputs, str(recording)),
                         RunMessages.from_entries(result.recorded_outputs, str(recording)), cfg)


@pytest.fixture(scope="session")
def replay_through() -> ReplayThrough:
    """``replay_through(recording, config, overrides=None, virtual=True, speed=1.0,
    group=None)``; a golden's name (``"gaze-builtin1-6s.mcap"``) may stand for the
    recording, and its config is then the default."""

    def go(recording: str | Path, config: SwarmConfig | None = None,
           **kwargs: Any) -> ReplayOutcome:
        if isinstance(recording, str) and recording in GOLDEN:
            config = config or golden_config(recording, REGISTRY)
            recording = GOLDEN[recording].path
        if config is None:
            raise ValueError("a recording that is not a golden one needs its config")
        return replay_outcome(recording, config, **kwargs)

    return go
