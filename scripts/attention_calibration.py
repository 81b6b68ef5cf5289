"""Calibrate the attention inference offline (docs/decisions/0111).

Human-Head's output does not depend on what the robot does (the explainer is scripted), so one
run per (seed, noise level) of a reduced swarm (the player, Human-Head, Robot-Head) records
everything `AttentionMapProcess` reads: Human-Head's poses, its noise percept and the marker
frames' index tips. `replay` then steps `GazeInference` and the hands' rule at Gaze-Map's 20 Hz
on the recording, for any parameters, and scores the estimate against the scenario's truth:
the median angle to the true eyes-to-target line, and how often the focus is on the true
target ("away" glances left out), what a wrong focus was on, and (``ATTN_MAP=1``) whether a
gaze map stepped on the focus is ready for Mutual-Attention on the right part. Calibration
seeds only (configs/evaluation.toml).

    python scripts/attention_calibration.py record --seeds 1 2 3 4 --levels 0 0.25 --out DIR
    ATTN_MAP=1 python scripts/attention_calibration.py sweep DIR --set snap=false,true
    python scripts/attention_calibration.py diagnose --seeds 1 2 3 4 --levels 0 0.25

`diagnose` runs the whole swarm and counts, for the time the explainer truly looks at an
object, what perception offered (Mutual-Attention's conditions met with the map on the
object, or the first that failed: the focus off the object, the map's strongest mode on
another, the mode weak or not the most recent, speech too short) against what the robot did
(mutual attention, his face, elsewhere); docs/decisions/0112.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import os
import pickle
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from actors.evaluation.gaze_error import target_points
from actors.gaze.attention import (
    L_INDEX,
    R_INDEX,
    AttentionParams,
    GazeInference,
    attended_focus,
    pointed_part,
)
from actors.gaze.gazefocus import GazeFocusParams
from actors.gaze.gazemap import GazeMap, GazeMapParams
from actors.gaze.messages import HeadPose, MarkerFrame
from actors.gaze.session import DEFAULT_CONFIG, run_scenario
from actors.scenario import Scenario, load_config
from actors.scenario.generator import generate_for_seed
from eica_async import Message, Sample

KEEP = ("human_head", "robot_head")
MAP = os.environ.get("ATTN_MAP") == "1"  # also step a gaze map on the focus (diagnostic)
GAZE_RATE_HZ = 20.0


def reduced_config(out: Path) -> Path:
    """configs/gaze.toml with only the components Human-Head's output needs."""
    text = Path(DEFAULT_CONFIG).read_text()
    head, *blocks = text.split("[[actors.params.components]]")
    kept = [b for b in blocks if any(f'name = "{k}"' in b.split("\n[[actors]]")[0] for k in KEEP)]
    # the last component block runs on to the next [[actors]] table, if any
    tail = blocks[-1].split("\n[[actors]]", 1)
    rest = "\n[[actors]]" + tail[1] if len(tail) == 2 else ""
    body = head + "".join("[[actors.params.components]]" + b.split("\n[[actors]]")[0]
                          for b in kept) + rest
    body = body.replace('"robovie2.toml"', f'"{Path(DEFAULT_CONFIG).parent / "robovie2.toml"}"')
    out.write_text(body)
    return out


def record(scenario: Scenario, level: float, noise_seed: int, config: Path) -> dict[str, Any]:
    poses: list[tuple[float, tuple[float, ...], tuple[float, ...], bool]] = []
    noise: list[tuple[float, float]] = []
    tips: list[tuple[float, np.ndarray, np.ndarray]] = []

    def on_pose(_k: str, m: Message) -> None:
        if isinstance(m, HeadPose):
            poses.append((m.stamp, m.position, m.direction, m.valid))

    def on_noise(_k: str, m: Message) -> None:
        if isinstance(m, Sample):
            noise.append((m.stamp, float(m.values.get("ratio", 1.0))))

    def on_frame(_k: str, m: Message) -> None:
        if isinstance(m, MarkerFrame):
            tips.append((m.stamp, m.positions[[L_INDEX, R_INDEX]].astype(np.float64),
                         m.valid[[L_INDEX, R_INDEX]].copy()))

    run_scenario(scenario, config_path=config, noise_level=level, noise_seed=noise_seed,
                 taps={"percept/human_head": on_pose, "percept/human_head_noise": on_noise,
                       "sensor/markers": on_frame})
    return {"poses": poses, "noise": noise, "tips": tips}


def _latest(stamps: np.ndarray, t: float) -> int:
    return int(np.searchsorted(stamps, t, side="right")) - 1


def replay(scenario: Scenario, rec: dict[str, Any], params: AttentionParams,
           focus: GazeFocusParams) -> dict[str, float]:
    """The inference stepped at 20 Hz on a recording, scored against the truth."""
    poses, noise, tips = rec["poses"], rec["noise"], rec["tips"]
    p_t = np.array([p[0] for p in poses])
    n_t = np.array([n[0] for n in noise]) if noise else np.zeros(0)
    f_t = np.array([f[0] for f in tips])
    parts: list[tuple[float, float, float]] = [
        (float(x), float(y), float(z)) for x, y, z in scenario.scene.parts.values()]
    fx, fy, fz = (float(v) for v in scenario.scene.robot_face)
    targets = [*parts, (fx, fy, fz)]
    points, index = target_points(scenario)
    names = scenario.truth.target_names if scenario.truth is not None else ()
    part_index = {n: i for i, n in enumerate(scenario.scene.parts)}
    want = np.array([part_index.get(n, len(parts) if n == "listener" else -1) for n in names])
    inf = GazeInference(params)
    gmap = GazeMap(_configured_map()) if MAP else None
    strong, ready, on_part, at_robot_steps = 0, 0, 0, 0
    part_xyz = np.asarray(parts, dtype=np.float64)
    errs, hits, total = [], 0, 0
    wrong = {"none": 0, "listener": 0, "part": 0}
    dt = 1.0 / GAZE_RATE_HZ
    for k in range(1, int(scenario.n_frames / scenario.rate_hz * GAZE_RATE_HZ)):
        t = k * dt
        i = _latest(p_t, t)
        j = _latest(f_t, t)
        if i < 0 or j < 0:
            continue
        _, pos, d, valid = poses[i]
        if not valid:
            continue
        m = _latest(n_t, t) if len(n_t) else -1
        ratio = noise[m][1] if m >= 0 else 1.0
        est = inf.step(t, d, ratio)
        if params.average_tips:
            j0 = max(0, _latest(f_t, t - dt) + 1)
            window = tips[j0:j + 1] or [tips[j]]
        else:
            window = [tips[j]]
        pts = []
        for q in range(2):
            seen = [w[1][q] for w in window if w[2][q]]
            if seen:
                x, y, z = np.mean(np.asarray(seen), axis=0).tolist()
                pts.append((x, y, z))
        pointed = pointed_part(pts, parts, params.hand_radius) if params.enabled else -1
        if pointed >= 0:
            seen = np.asarray(parts[pointed]) - np.asarray(pos)
            inf.evidence(t, d, seen / np.linalg.norm(seen))
        fr = min(scenario.n_frames - 1, round(t * scenario.rate_hz))
        truth_k = int(index[fr])
        if not np.all(np.isfinite(points[fr])):
            continue  # "away"
        assert scenario.truth is not None
        to = points[fr] - scenario.truth.position[fr].astype(np.float64)
        c = float(np.dot(to, est) / np.linalg.norm(to) / np.linalg.norm(est))
        errs.append(math.degrees(math.acos(max(-1.0, min(1.0, c)))))
        f = attended_focus(pos, est, targets, len(parts), pointed, params, focus, d)
        if gmap is not None:
            at_robot = f.target == len(parts)
            gmap.spread_scale = ratio  # Gaze-Map's spread_with_noise
            gmap.step(None if at_robot else f.point, t)
            strong += int(gmap.max_weight() >= 5.0)
            at_robot_steps = at_robot_steps + 1 if at_robot else 0
            if 0 <= want[truth_k] < len(parts):
                # what Mutual-Attention needs: the strongest mode is the most recent place,
                # strong, and on the part truly looked at
                on_part += 1
                mode = gmap.strongest()
                if (mode is not None and gmap.max_weight() >= 5.0 and at_robot_steps < 6
                        and mode.id == gmap.most_recent_id()):
                    k = int(np.argmin(np.linalg.norm(part_xyz - mode.mu, axis=1)))
                    ready += int(k == want[truth_k]
                                 and float(np.linalg.norm(part_xyz[k] - mode.mu)) <= 0.12)
        total += 1
        hits += int(f.target == want[truth_k])
        if f.target != want[truth_k]:  # what a wrong focus was on instead
            kind = ("none" if f.target < 0 else "listener" if f.target == len(parts)
                    else "part")
            wrong[kind] += 1
    out = {"median_deg": float(np.median(errs)), "on_target": hits / max(total, 1),
           "movements": inf.movements,
           **{f"wrong_{k}": v / max(total, 1) for k, v in wrong.items()}}
    if gmap is not None:
        out["strong_map"] = strong / max(total, 1)  # Mutual-Attention's min_weight (5) met
        out["map_ready"] = ready / max(on_part, 1)  # ... and the map on the true part
    return out


# -- diagnose: where mutual attention is lost ----------------------------------------------

PERCEPT = ("ready", "focus_off", "map_other", "map_weak", "not_speaking")
ROBOT = ("shared", "at_face", "elsewhere")


def diagnose(scenario: Scenario, level: float, noise_seed: int,
             duration_s: float | None, tol_obj: float, tol_face: float,
             overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """One full-swarm run; each 50 Hz sample in which the explainer truly looks at an object
    is counted by what perception offered (`PERCEPT`: Mutual-Attention's conditions met with
    the map on the right object, or the first that failed) and what the robot did (`ROBOT`)."""
    from actors.evaluation.truth import human_truth_at
    from actors.gaze.messages import Flag, GazeMapState
    from actors.scenario.metrics import angle_to

    maps: list[tuple[float, Any, int, int, float, Any]] = []
    speak: list[tuple[float, float]] = []

    def on_map(_k: str, m: Message) -> None:
        if isinstance(m, GazeMapState):
            mu = None
            if m.strongest >= 0:
                row = np.flatnonzero(m.ids == m.strongest)
                mu = m.means[row[0]].copy() if row.size else None
            maps.append((m.stamp, m.focus, m.strongest, m.most_recent, m.max_weight, mu))

    def on_speak(_k: str, m: Message) -> None:
        if isinstance(m, Flag):
            speak.append((m.stamp, m.duration if m.value else 0.0))

    run = run_scenario(scenario, noise_level=level, noise_seed=noise_seed,
                       duration_s=duration_s, overrides=overrides,
                       taps={"percept/gaze_map": on_map, "percept/speaking": on_speak})
    times = np.asarray(run.times)
    grid = np.arange(times[0], run.robot_s, 0.02)
    i = np.clip(np.searchsorted(times, grid, side="right") - 1, 0, times.size - 1)
    rp, rd = run.robot_pos[i], run.robot_dir[i]
    truth = human_truth_at(scenario, grid, rp)
    _, objs = scenario.scene.objects()
    h_ang = angle_to(truth.position[:, None], truth.direction[:, None], objs[None])
    r_ang = angle_to(rp[:, None], rd[:, None], objs[None])
    h_obj = np.where(np.nanmin(h_ang, axis=1) <= tol_obj, np.nanargmin(h_ang, axis=1), -1)
    r_at_face = angle_to(rp, rd, truth.position) <= tol_face
    m_t = np.array([m[0] for m in maps])
    s_t = np.array([s[0] for s in speak])
    counts = {f"{p}/{r}": 0 for p in PERCEPT for r in ROBOT}
    onset, look_start, prev = 0, 0.0, -1
    for g, t in enumerate(grid):
        k = int(h_obj[g])
        if k != prev:
            look_start, prev = float(t), k
        if k < 0:
            continue
        robot = ("shared" if r_ang[g, k] <= tol_obj else
                 "at_face" if r_at_face[g] else "elsewhere")
        if robot != "shared" and t - look_start < 1.5:
            onset += 1
        j = _latest(m_t, t)
        q = _latest(s_t, t)
        if j < 0:
            percept = "focus_off"
        else:
            _, focus, strongest, recent, weight, mu = maps[j]
            if focus is None or _nearest(objs, focus) != k:
                percept = "focus_off"
            elif mu is None or _nearest(objs, mu) != k:
                percept = "map_other"
            elif strongest != recent or weight < 5.0:
                percept = "map_weak"
            elif q < 0 or speak[q][1] <= 2.0:
                percept = "not_speaking"
            else:
                percept = "ready"
        counts[f"{percept}/{robot}"] += 1
    looking = int((h_obj >= 0).sum())
    share = {k: round(100.0 * v / max(looking, 1), 1) for k, v in counts.items()}
    misses = looking - sum(v for k, v in counts.items() if k.endswith("/shared"))
    return {"looking_s": looking * 0.02, "percent_of_looking": share,
            "misses_in_first_1.5s_of_a_look": round(100.0 * onset / max(misses, 1), 1)}


def _nearest(objs: np.ndarray, point: Any) -> int:
    """The object nearest `point` (within 12 cm), -1 for none."""
    d = np.linalg.norm(objs - np.asarray(point, dtype=np.float64), axis=1)
    k = int(np.argmin(d))
    return k if d[k] <= 0.12 else -1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("--scenario-config", type=Path, default=Path("configs/scenario-realistic.toml"))
    r.add_argument("--seeds", type=int, nargs="+", required=True)
    r.add_argument("--levels", type=float, nargs="+", default=[0.0, 0.25])
    r.add_argument("--noise-seed-base", type=int, default=7000)
    r.add_argument("--out", type=Path, required=True)
    s = sub.add_parser("sweep")
    s.add_argument("dir", type=Path)
    s.add_argument("--set", nargs="*", default=[], metavar="KEY=V1,V2")
    d = sub.add_parser("diagnose")
    d.add_argument("--scenario-config", type=Path, default=Path("configs/scenario-realistic.toml"))
    d.add_argument("--seeds", type=int, nargs="+", required=True)
    d.add_argument("--levels", type=float, nargs="+", default=[0.0, 0.25])
    d.add_argument("--duration", type=float, default=None)
    d.add_argument("--noise-seed-base", type=int, default=7000)
    d.add_argument("--override", nargs="*", default=[], metavar="COMPONENT.KEY=JSON",
                   help="e.g. gaze_map.attention.snap=true")
    args = ap.parse_args(argv)
    if args.cmd == "diagnose":
        overrides = {k: json.loads(v) for k, v in (a.split("=", 1) for a in args.override)}
        cfg = load_config(args.scenario_config)
        for seed in args.seeds:
            scenario = generate_for_seed(seed, None, cfg)
            for level in args.levels:
                out = diagnose(scenario, level, args.noise_seed_base + seed, args.duration,
                               math.radians(cfg.metrics.object_deg),
                               math.radians(cfg.metrics.face_deg), overrides)
                print(json.dumps({"seed": seed, "level": level, **out}), flush=True)
        return 0
    if args.cmd == "record":
        args.out.mkdir(parents=True, exist_ok=True)
        cfg = load_config(args.scenario_config)
        with tempfile.TemporaryDirectory() as tmp:
            config = reduced_config(Path(tmp) / "reduced.toml")
            for seed in args.seeds:
                scenario = generate_for_seed(seed, None, cfg)
                for level in args.levels:
                    rec = record(scenario, level, args.noise_seed_base + seed, config)
                    with open(args.out / f"{seed}-{level}.pkl", "wb") as fh:
                        pickle.dump({"scenario": scenario, "level": level, "seed": seed,
                                     **rec}, fh)
                    print(f"recorded seed {seed} level {level}", flush=True)
        return 0
    base = _configured_attention()
    grid = {k: [json.loads(v) for v in vs.split(",")] for k, vs in
            (a.split("=", 1) for a in args.set)}
    recs = [pickle.loads(f.read_bytes()) for f in sorted(args.dir.glob("*.pkl"))]
    focus = _configured_focus()
    for combo in itertools.product(*grid.values()):
        params = dataclasses.replace(base, **dict(zip(grid, combo, strict=True)))
        rows = {}
        for rec in recs:
            m = replay(rec["scenario"], rec, params, focus)
            rows[f"{rec['seed']}@{rec['level']}"] = m
        by_level: dict[float, list[dict[str, float]]] = {}
        for rec in recs:
            by_level.setdefault(rec["level"], []).append(rows[f"{rec['seed']}@{rec['level']}"])
        summary = {str(lv): {"median_deg": round(float(np.mean([x["median_deg"] for x in v])), 2),
                             "on_target": round(float(np.mean([x["on_target"] for x in v])), 3),
                             "movements": float(np.mean([x["movements"] for x in v])),
                             **({"map_ready": round(float(np.mean([x["map_ready"] for x in v])),
                                                    3)} if MAP else {})}
                   for lv, v in sorted(by_level.items())}
        print(json.dumps({"set": dict(zip(grid, combo, strict=True)), "mean": summary,
                          "runs": {k: {a: round(b, 3) for a, b in v.items()}
                                   for k, v in rows.items()}}), flush=True)
    return 0


def _component_params(kind_name: str) -> dict[str, Any]:
    import tomllib
    cfg = tomllib.loads(Path(DEFAULT_CONFIG).read_text())
    for actor in cfg["actors"]:
        for c in actor.get("params", {}).get("components", []):
            if c["name"] == "gaze_map":
                return dict(c["params"].get(kind_name, {}))
    return {}


def _configured_attention() -> AttentionParams:
    raw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                           for k, v in _component_params("attention").items()}
    return AttentionParams(**raw)


def _configured_map() -> GazeMapParams:
    return GazeMapParams(**_component_params("map"))


def _configured_focus() -> GazeFocusParams:
    return GazeFocusParams(**_component_params("focus"))


if __name__ == "__main__":
    sys.exit(main())
