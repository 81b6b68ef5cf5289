"""The paper's Fig. 3 story on a hand-made scene, through the whole swarm in virtual time:
looking around, eye contact, a polite break of the intention to look, attention to the object."""

from __future__ import annotations

import numpy as np
import pytest

from actors.gaze.session import run_scenario
from eica_async import ChannelCommand, Message

from .scenes import scripted

TURN_S = 45.0   # the explainer looks at the robot until here, then at the knob


@pytest.fixture(scope="module")
def story() -> tuple[list[tuple[float, str]], object, object]:
    scene = scripted([(0.0, "robot"), (TURN_S, "knob")], 60.0)
    commands: list[tuple[float, str]] = []

    def command(_key: str, msg: Message) -> None:
        assert isinstance(msg, ChannelCommand)
        commands.append((msg.stamp, msg.sources[0]))

    run = run_scenario(scene, taps={"command/head": command})
    return commands, run, scene


def _phases(commands: list[tuple[float, str]]) -> list[tuple[float, str]]:
    out: list[tuple[float, str]] = []
    for t, src in commands:
        if not out or out[-1][1] != src:
            out.append((t, src))
    return out


def test_the_sequence_of_fig_3(story: tuple) -> None:  # type: ignore[type-arg]
    commands, _run, _scene = story
    phases = _phases(commands)
    assert [p for _, p in phases] == ["lookAround", "followFace", "followObject"]
    start_contact = phases[1][0]
    assert start_contact < 10.0          # eye contact soon after the explainer looks
    assert phases[2][0] > TURN_S         # the object only once he looks at it...
    assert phases[2][0] < TURN_S + 6.0   # ...and soon after


def test_be_polite_breaks_the_intention_during_long_eye_contact(story: tuple) -> None:  # type: ignore[type-arg]
    _commands, run, _scene = story
    t, face = run.plan_times, run.intentionality["followFace"]
    before = face[(t > 15.0) & (t < 25.0)]     # eye contact, under tau_p (25 s)
    after = face[(t > 38.0) & (t < TURN_S)]    # still eye contact, past tau_p
    assert np.nanmax(before) > 0.9
    assert np.nanmax(after) < 0.7


def test_the_head_ends_on_the_object(story: tuple) -> None:  # type: ignore[type-arg]
    _commands, run, scene = story
    knob = np.asarray(scene.scene.parts["knob"])
    end = run.times > 57.0
    to = knob - run.robot_pos[end]
    cos = np.sum(to * run.robot_dir[end], axis=1) / np.linalg.norm(to, axis=1)
    # This scripted explainer points the head itself at the knob; Gaze-Map's eye-head
    # inference (docs/decisions/0110) carries such a head past it, and with no hand on a
    # part only the arc search (docs/decisions/0111) brings the focus back to the knob:
    # 9.0 deg with it, 11.3 without (9.4 with the inference off).
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 10.0
