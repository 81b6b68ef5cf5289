"""The two-level integrator on hand-computed examples."""

from __future__ import annotations

import math

import pytest

from eica_async import Action, ActorSpec, Category, ChannelSpec, IntegratorTrace, integrate

from .helpers import config, make, run_for


def _a(source: str, i: float, yaw: float, stamp: float = 0.0, ttl: float = 1.0) -> Action:
    return Action("head", {"yaw": yaw}, source, i, stamp, ttl)


def test_select_highest_intentionality_wins() -> None:
    out = integrate([_a("a", 0.3, 1.0), _a("b", 0.7, 2.0), _a("c", 0.5, 3.0)],
                    ChannelSpec("select"), 0.05, 0.0)
    assert out.command == {"yaw": 2.0}
    assert out.winner == "b"
    assert {e.source: e.weight for e in out.entries} == {"a": 0.0, "b": 1.0, "c": 0.0}


def test_select_tie_is_broken_by_name_deterministically() -> None:
    for order in ([_a("zeta", 0.5, 1.0), _a("alpha", 0.5, 2.0)],
                  [_a("alpha", 0.5, 2.0), _a("zeta", 0.5, 1.0)]):
        assert integrate(order, ChannelSpec("select"), 0.0, 0.0).winner == "alpha"


def test_level_one_mutes_plans_under_threshold() -> None:
    out = integrate([_a("loud", 0.04, 1.0), _a("quiet", 0.02, 2.0)], ChannelSpec("select"),
                    0.05, 0.0)
    assert out.command is None
    assert all(e.muted for e in out.entries)


def test_blend_weights_by_intentionality() -> None:
    # weights 0.25 and 0.75: 0.25*1 + 0.75*3 = 2.5
    out = integrate([_a("a", 0.2, 1.0), _a("b", 0.6, 3.0)], ChannelSpec("blend"), 0.05, 0.0)
    assert out.command == pytest.approx({"yaw": 2.5})
    assert {e.source: e.weight for e in out.entries} == pytest.approx({"a": 0.25, "b": 0.75})


def test_blend_of_angles_wraps_around() -> None:
    # +170 deg and -170 deg, equal weight: the mean is 180 deg, not 0
    a, b = math.radians(170), math.radians(-170)
    out = integrate([_a("a", 0.5, a), _a("b", 0.5, b)], ChannelSpec("blend", angles=("yaw",)),
                    0.0, 0.0)
    assert out.command is not None
    assert abs(abs(out.command["yaw"]) - math.pi) < 1e-9


def test_blend_muted_plan_takes_no_share() -> None:
    out = integrate([_a("a", 0.01, 10.0), _a("b", 0.5, 2.0)], ChannelSpec("blend"), 0.05, 0.0)
    assert out.command == {"yaw": 2.0}


def test_expired_actions_are_ignored() -> None:
    fresh, stale = _a("fresh", 0.2, 1.0, stamp=1.0, ttl=0.5), _a("stale", 0.9, 5.0, 0.0, 0.5)
    out = integrate([fresh, stale], ChannelSpec("select"), 0.05, 1.2)
    assert out.command == {"yaw": 1.0}
    assert [e.expired for e in out.entries] == [False, True]


def test_integrator_sends_one_command_per_cycle_and_a_trace() -> None:
    log: list[tuple[float, dict[str, float]]] = []
    cfg = config(ActorSpec("t.constant", "p1", intentionality=0.3, params={"value": 1.0}),
                 ActorSpec("t.constant", "p2", intentionality=0.6, params={"value": 2.0}),
                 ActorSpec("t.recorder", "exec", params={"log": log}), mode="blend")
    node = make(cfg)
    traces: list[IntegratorTrace] = []
    node.transport.subscribe(node.bus.key(Category.TRACE, "head"),
                             lambda _k, m: traces.append(m))  # type: ignore[arg-type]
    run_for(node, 1.0)
    # 100 Hz over 1 s; the cycle at t=0 runs before any plan has acted, so it has nothing
    assert len(traces) == 99
    assert [round(t.stamp, 6) for t in traces[:2]] == [0.01, 0.02]
    last = traces[-1]
    assert last.result == pytest.approx({"yaw": (0.3 * 1 + 0.6 * 2) / 0.9})
    assert sorted(e.source for e in last.entries) == ["p1", "p2"]
    assert log[-1][1] == pytest.approx({"yaw": 5 / 3})
