"""A gaze recording replayed through configs/gaze-distributed.toml over real zenoh.

The recording is made here, in one process and virtual time (20 s of built-in scenario 1).
The sensor group then replays it in this process at real speed while perception, control,
plans and motion are `eica node --follow-clock` processes; the robot's behaviour figures
must stay within stated tolerances of the recorded run's."""

from __future__ import annotations

from pathlib import Path

import pytest

from eica_async import ComponentRegistry, load_config, run
from eica_async.record import record

from .conftest import ReplayThrough
from .golden import ROOT
from .test_zenoh_replay import _followers, _on, router  # noqa: F401 (the fixture)

pytestmark = pytest.mark.zenoh
REGISTRY = ComponentRegistry.with_plugins()
SPEED = 1.0  # real time: at 2x a loaded machine's nodes step too few cycles
SECONDS = 20.0
#: percentage points the distributed real-time replay may differ from the recorded
#: virtual-time run (processes start, join and stop at slightly different instants)
TOLERANCE = 15.0


def test_gaze_replay_over_zenoh_keeps_the_behaviour(router: str, tmp_path: Path,  # noqa: F811
                                                    replay_through: ReplayThrough) -> None:
    recording = tmp_path / "gaze.mcap"
    run(record, load_config(ROOT / "configs" / "gaze.toml", REGISTRY), REGISTRY, recording,
        SECONDS, True)
    (tmp_path / "gaze.toml").write_text((ROOT / "configs" / "gaze.toml").read_text("utf-8"),
                                        encoding="utf-8")
    path = _on(ROOT / "configs" / "gaze-distributed.toml", router, tmp_path)
    config = load_config(path, REGISTRY)
    here = next(a.group for a in config.actors if a.kind == "gaze.scenario_player")
    procs = _followers(path, config, here, tmp_path)
    try:
        out = replay_through(recording, config, virtual=False, speed=SPEED, group=here)
    finally:
        for p in procs:
            p.close()
    recorded = out.behaviour(out.recorded)
    replayed = out.behaviour()
    assert out.messages("percept/robot_head"), "Robot-Head never reported a head pose"
    for key in ("gaze_toward_instructor", "mutual_gaze"):
        assert abs(replayed[key] - recorded[key]) <= TOLERANCE, (key, recorded, replayed)
