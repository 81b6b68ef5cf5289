"""``eica view``: a recording as a Rerun file, so a user sees why the robot moved.

The 3-D scene (``scene/``): the motion-capture markers (decimated), the
explainer's head and line of sight (``percept/human_head``), the robot's head
and line of sight (``percept/robot_head``), the gaze map's Gaussians as spheres of
radius sigma (``percept/gaze_map``) and the human's gaze focus. The time series:
each motor plan's intentionality and the winner as the integrator saw them
(``trace/head``), the percepts the control processes act on (speaking,
confirming, the map's strongest weight), reflexes, and, when the scenario is
known, the behaviours (robot looks at the face, mutual gaze, mutual attention).
Everything is on one timeline, ``time``: bus time in seconds.

It only writes a file; it never opens a viewer (``rerun FILE.rrd`` does that).
"""

from __future__ import annotations

import dataclasses
import math
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from actors.evaluation.truth import human_truth_at
from actors.gaze.messages import Flag, GazeMapState, MarkerFrame
from actors.scenario import Scenario, Tolerances, behaviour_series
from eica_async.record import read_entries

from .outputs import HUMAN_HEAD, ROBOT_HEAD, RunMessages

TIMELINE = "time"
SIGHT_M = 1.2   # length of a drawn line of sight (m): past the explainer at ~1 m
HUMAN_RGB = (230, 120, 40)
ROBOT_RGB = (40, 140, 230)


@dataclasses.dataclass(frozen=True, slots=True)
class ViewStats:
    """What went into the Rerun file."""

    out: str
    marker_frames: int
    gaze_map_frames: int
    head_poses: int
    plans: tuple[str, ...]
    reflexes: int
    behaviours: bool
    #: why there are no behaviour series, in one line ("" when there are)
    no_behaviours: str = ""

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def write_rrd(recording: str | Path, out: str | Path, *, marker_hz: float = 20.0,
              scenario: Scenario | None = None, tolerances: Tolerances | None = None,
              application_id: str = "eica", no_scenario: str = "no scenario given"
              ) -> ViewStats:
    """Write the Rerun file ``out`` from the MCAP ``recording`` (read whole, CRC-checked)."""
    entries, meta = read_entries(recording)
    run = RunMessages.from_entries(entries, str(recording))
    # A recording id derived from the file: the same recording gives the same id.
    rid = uuid.uuid5(uuid.NAMESPACE_URL, str(Path(recording).resolve()))
    rec = rr.RecordingStream(application_id, recording_id=rid)
    rec.set_log_time_enabled(False)  # bus time only: the same recording, the same file
    rec.save(str(out))
    rec.log("", rr.TextDocument(_describe(meta)), static=True)
    markers = _log_markers(rec, run, marker_hz)
    heads = _log_head(rec, run, HUMAN_HEAD, "scene/human_head", HUMAN_RGB)
    heads += _log_head(rec, run, ROBOT_HEAD, "scene/robot_head", ROBOT_RGB)
    maps = _log_gaze_map(rec, run)
    plans = _log_plans(rec, run)
    _log_flags(rec, run)
    reflexes = _log_reflexes(rec, run)
    why = no_scenario
    if scenario is not None and tolerances is not None:
        why = _log_behaviours(rec, run, scenario, tolerances)
    rec.flush()
    rec.disconnect()
    return ViewStats(str(out), markers, maps, heads, plans, reflexes, not why, why)


def _describe(meta: dict[str, str]) -> str:
    keep = ("config_file", "seed", "clock", "duration_s", "eica_async", "python")
    return "\n".join(f"{k}: {meta[k]}" for k in keep if k in meta)


def _times(values: list[float]) -> rr.TimeColumn:
    return rr.TimeColumn(TIMELINE, duration=np.asarray(values, dtype=np.float64))


def _log_markers(rec: rr.RecordingStream, run: RunMessages, hz: float) -> int:
    frames, last = 0, None
    for t, m in run.by_topic.get("sensor/markers", []):
        # the first frame of each 1/hz slot: no drift whatever the capture rate
        slot = math.floor(t * hz + 1e-9)
        if slot == last or not isinstance(m, MarkerFrame):
            continue
        last = slot
        pos = np.asarray(m.positions, dtype=np.float32)
        valid = np.asarray(m.valid, dtype=bool)
        rec.set_time(TIMELINE, duration=t)
        rec.log("scene/markers", rr.Points3D(pos[valid], radii=0.006,
                                             colors=(200, 200, 200)))
        frames += 1
    return frames


def _log_head(rec: rr.RecordingStream, run: RunMessages, topic: str, path: str,
              rgb: tuple[int, int, int]) -> int:
    head = run.head(topic)
    if not len(head):
        return 0
    times = [_times(list(head.t))]
    rec.send_columns(f"{path}/position", times,
                     rr.Points3D.columns(positions=head.position, radii=[0.04] * len(head),
                                         colors=[rgb] * len(head)))
    rec.send_columns(f"{path}/line_of_sight", times,
                     rr.Arrows3D.columns(origins=head.position,
                                         vectors=head.direction * SIGHT_M,
                                         colors=[rgb] * len(head)))
    return len(head)


def _log_gaze_map(rec: rr.RecordingStream, run: RunMessages) -> int:
    rows = [(t, m) for t, m in run.by_topic.get("percept/gaze_map", [])
            if isinstance(m, GazeMapState)]
    for t, m in rows:
        rec.set_time(TIMELINE, duration=t)
        means = np.asarray(m.means, dtype=np.float64).reshape(-1, 3)
        sigmas = np.asarray(m.sigmas, dtype=np.float64)
        weights = np.asarray(m.weights, dtype=np.float64)
        ids = np.asarray(m.ids)
        strongest = m.strongest
        labels = [f"{i}: w={w:.2f}" for i, w in zip(ids, weights, strict=True)]
        colors = [(250, 60, 60) if int(i) == strongest else (120, 200, 120) for i in ids]
        rec.log("scene/gaze_map", rr.Ellipsoids3D(
            centers=means, half_sizes=np.repeat(sigmas[:, None], 3, axis=1), colors=colors,
            labels=labels, fill_mode=rr.components.FillMode.MajorWireframe))
        if m.focus is not None:
            rec.log("scene/gaze_focus", rr.Points3D([m.focus], radii=0.02, colors=HUMAN_RGB,
                                                    labels=[m.focus_target]))
        else:
            rec.log("scene/gaze_focus", rr.Clear(recursive=False))
        rec.log("percepts/gaze_map_max_weight", rr.Scalars(m.max_weight))
    return len(rows)


def _log_plans(rec: rr.RecordingStream, run: RunMessages) -> tuple[str, ...]:
    plans = run.plans("head")
    if not len(plans.t):
        return ()
    times = [_times(list(plans.t))]
    for name, series in plans.intentionality.items():
        ok = ~np.isnan(series)
        rec.send_columns(f"plans/intentionality/{name}", [_times(list(plans.t[ok]))],
                         rr.Scalars.columns(scalars=series[ok]))
    names = sorted(plans.intentionality)
    index = {n: i for i, n in enumerate(names)}
    winners = np.array([index.get(w, -1) for w in plans.winner], dtype=np.float64)
    rec.log("plans/winner", rr.SeriesPoints(names=["winner (index in plans)"]), static=True)
    rec.send_columns("plans/winner", times, rr.Scalars.columns(scalars=winners))
    last = None
    for t, w in zip(plans.t, plans.winner, strict=True):
        if w != last:
            rec.set_time(TIMELINE, duration=float(t))
            rec.log("plans/log", rr.TextLog(f"{w or 'no plan'} drives the head"))
            last = w
    return tuple(names)


def _log_flags(rec: rr.RecordingStream, run: RunMessages) -> None:
    for name in ("speaking", "confirming"):
        rows = [(t, m) for t, m in run.by_topic.get(f"percept/{name}", [])
                if isinstance(m, Flag)]
        if rows:
            values = np.array([float(m.value) for _, m in rows])
            rec.send_columns(f"percepts/{name}", [_times([t for t, _ in rows])],
                             rr.Scalars.columns(scalars=values))


def _log_reflexes(rec: rr.RecordingStream, run: RunMessages) -> int:
    rows = run.reflexes()
    for t, topic, m in rows:
        rec.set_time(TIMELINE, duration=t)
        rec.log("reflexes/log", rr.TextLog(f"{topic}: {getattr(m, 'command', m)}",
                                           level="WARN"))
        rec.log(f"reflexes/{topic.split('/', 1)[1]}", rr.Scalars(1.0))
    return len(rows)


def _log_behaviours(rec: rr.RecordingStream, run: RunMessages, scenario: Scenario,
                    tolerances: Tolerances) -> str:
    """Log the behaviour series; "" or why there are none."""
    head = run.head(ROBOT_HEAD)
    if not len(head):
        return f"the recording has no valid robot head pose ({ROBOT_HEAD})"
    truth = human_truth_at(scenario, head.t, head.position)
    if not np.isfinite(truth.direction).any():
        return (f"scenario {scenario.name!r} gives no human head pose and no annotated gaze "
                "target to compare with")
    _, objects = scenario.scene.objects()
    b = behaviour_series(head.position, head.direction, truth.position, truth.direction,
                         objects, tolerances)
    times = [_times(list(head.t))]
    for name in ("gaze_toward_instructor", "mutual_gaze", "mutual_attention",
                 "human_looks_at_robot"):
        rec.send_columns(f"behaviours/{name}", times,
                         rr.Scalars.columns(scalars=np.asarray(getattr(b, name), float)))
    return ""
