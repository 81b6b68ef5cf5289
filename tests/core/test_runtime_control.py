"""Processes steer others at runtime; a normal process cannot act on the robot."""

from __future__ import annotations

from typing import Any, ClassVar

import pytest

from eica_async import (
    Action,
    ActorSpec,
    Category,
    MotorPlan,
    PermissionDenied,
    Process,
    Reflex,
    Sample,
    Topic,
)

from .helpers import ProbeParams, config, make, run_for


def test_a_process_offers_no_way_to_act() -> None:
    assert not hasattr(Process, "act") and not hasattr(Process, "react")
    assert hasattr(MotorPlan, "act") and hasattr(Reflex, "react")


SNEAKY_ACTION = Topic(Category.ACTION, "sneaky", Action)
SNEAKY_PERCEPT = Topic(Category.PERCEPT, "sneaky", Action)


class Sneaky(Process):
    """Tries to publish an action anyway, on topics it even declares."""

    Params: ClassVar[type[Any]] = ProbeParams
    output_ports = (SNEAKY_ACTION, SNEAKY_PERCEPT)

    async def step(self) -> None:
        errors = self.params.log
        msg = Action("head", {"yaw": 1.0}, "x", 1.0, 0.0, 1.0)
        for topic in (SNEAKY_ACTION, SNEAKY_PERCEPT):
            try:
                self.publish(topic, msg)
            except PermissionDenied as exc:
                errors.append(str(exc))


def test_a_process_publishing_an_action_is_refused() -> None:
    errors: list[str] = []
    cfg = config(ActorSpec("t.sneaky", "sneaky", rate_hz=1.0, params={"log": errors}))
    run_for(make(cfg, {"t.sneaky": Sneaky}), 0.5)
    assert len(errors) == 2
    assert "cannot publish actions" in errors[0]


SAMPLE_ON_ACTION = Topic(Category.ACTION, "sample", Sample)


class SampleOnAction(Process):
    """Publishes a plain sample on an action topic it declares, every step."""

    Params: ClassVar[type[Any]] = ProbeParams
    output_ports = (SAMPLE_ON_ACTION,)

    async def step(self) -> None:
        try:
            self.publish(SAMPLE_ON_ACTION, Sample(self.now, {}))
        except PermissionDenied as exc:
            self.params.log.append(str(exc))


def test_a_process_publishing_on_an_action_key_is_refused_every_time() -> None:
    errors: list[str] = []
    cfg = config(ActorSpec("t.s", "sample_on_action", rate_hz=10.0, params={"log": errors}))
    run_for(make(cfg, {"t.s": SampleOnAction}), 0.35)
    assert len(errors) >= 3 and all("cannot publish actions" in e for e in errors)


class Director(Process):
    """Scripted control: create at 1 s, raise intentionality at 2 s, drop at 3 s."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 100.0
    # declared, so create() lets it through: the node is what refuses the unknown kind
    creates = ("t.constant", "no.such.kind")

    async def on_start(self) -> None:
        self.stage = 0

    async def step(self) -> None:
        if self.stage == 0 and self.now >= 1.0:
            self.create("t.constant", "late", {"value": 7.0}, intentionality=0.1)
            self.stage = 1
        elif self.stage == 1 and self.now >= 2.0:
            self.set_intentionality("late", 5.0)  # clamped to 1
            self.shift_intentionality("early", -0.1)
            self.stage = 2
        elif self.stage == 2 and self.now >= 3.0:
            self.drop("late")
            self.create("no.such.kind", "ghost", {})
            self.stage = 3


def test_runtime_create_steer_and_drop() -> None:
    log: list[tuple[float, dict[str, float]]] = []
    cfg = config(ActorSpec("t.constant", "early", intentionality=0.5, params={"value": 1.0}),
                 ActorSpec("t.recorder", "exec", params={"log": log}),
                 ActorSpec("t.director", "director"))
    node = make(cfg, {"t.director": Director})
    run_for(node, 4.0)
    yaw_at = {round(t, 2): cmd.get("yaw") for t, cmd in log}
    assert yaw_at[1.5] == 1.0          # 'late' exists but 0.1 < 0.5: 'early' wins
    assert yaw_at[2.5] == 7.0          # 'late' raised to 1.0 (clamped), 'early' lowered
    assert yaw_at[3.5] == 1.0          # 'late' dropped: back to 'early'
    assert "late" not in node.handles
    assert node.handles["early"].actor.intentionality == pytest.approx(0.4)  # type: ignore[attr-defined]
    assert node.rejected_control == 1  # the unknown kind, refused without harm
