"""An evaluation's finished work, kept as it finishes: ``OUT/runs/``, one JSON file per run.

Each run (and each scenario build's account) is written the moment its result arrives,
atomically (a temporary file renamed), so an evaluation stopped by a signal, a failed run or
a crash loses only the runs still under way. ``manifest.json`` holds the fingerprint of what
made the runs: the code, the evaluation, gaze and scenario configs as loaded, the scenario
cut, the numeric libraries. ``eica evaluate --resume`` reuses the stored runs only when the
fingerprint is the same; otherwise it refuses, naming what differs.

JSON and not pickle: a user can read the runs while the evaluation goes on, and a float's
JSON text (Python's shortest repr) reads back to the same bits, so a resumed report is the
one an uninterrupted evaluation writes.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import sys
from collections.abc import Callable, Iterator
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from actors.evaluation.config import EvaluationConfig
from actors.evaluation.errors import EvaluationError
from actors.evaluation.runs import Built, RunResult, RunSpec, Source

FOLDER = "runs"
MANIFEST = "manifest.json"
FORMAT = 1

#: the packages whose code makes a run's figures (their .py files and native modules)
_CODE_PACKAGES = ("actors", "eica_async", "transports")
#: what only summarises, draws or schedules stored runs: a change there (a figure's
#: legend) needs no run again, the report is made afresh from the runs on every resume
_NOT_IN_RUNS = frozenset(f"actors/evaluation/{m}.py" for m in (
    "cli", "evaluate", "figures", "report", "stats", "store", "summary"))

Fingerprint = dict[str, str]


def fingerprint(cfg: EvaluationConfig, duration_s: float | None) -> dict[str, str]:
    """What made an evaluation's runs, part by part (each a short hash or a plain value)."""
    from actors.scenario import load_config as load_scenario_config
    from eica_async import ComponentRegistry
    from eica_async import load_config as load_swarm_config

    swarm = load_swarm_config(cfg.gaze_config, ComponentRegistry.with_plugins())
    return {
        "format": str(FORMAT),
        "code": code_hash(),
        "evaluation config": _digest(repr(cfg).encode()),
        "gaze config": _digest(repr(swarm).encode()),
        "scenario config": _digest(repr(load_scenario_config(cfg.scenario_config)).encode()),
        "--duration": "none" if duration_s is None else repr(float(duration_s)),
        "numpy": np.__version__,
        "python": sys.version.split()[0],
    }


def code_hash() -> str:
    """One hash over the source and native modules of the packages that make a run (not
    those that only report on stored runs)."""
    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for pkg in _CODE_PACKAGES:
        for f in sorted((root / pkg).rglob("*")):
            rel = f.relative_to(root).as_posix()
            if f.suffix in (".py", ".so") and rel not in _NOT_IN_RUNS and f.is_file():
                h.update(rel.encode() + b"\0")
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=64)
def _file_digest(path: str, _mtime_ns: int, _size: int) -> str:
    # a recording can be large, and every run of it asks: hash it once per version
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def source_key(src: Source) -> str:
    """A file-name-safe name for a source; a scenario file's content is part of it."""
    if src.kind == "file":
        p = Path(src.path)
        st = p.stat() if p.is_file() else None
        content = "gone" if st is None else _file_digest(str(p), st.st_mtime_ns, st.st_size)
        return f"{src.group}-file-{src.number}-{content}"
    return f"{src.group}-{src.kind}-{src.number}"


def run_key(spec: RunSpec) -> str:
    return f"{source_key(spec.source)}-level-{spec.level:.4f}"


class RunStore:
    """The runs folder of one report folder."""

    def __init__(self, out: Path, print_: Fingerprint) -> None:
        self.folder = out / FOLDER
        self.fingerprint = print_

    @classmethod
    def open(cls, out: Path, print_: Fingerprint, *, resume: bool) -> RunStore:
        """The store of ``out``: new, or (``resume``) the earlier one if made the same way.

        Without ``resume``, finished runs already there are an error (they are never thrown
        away unasked); with it, a store made by other code or configs is one."""
        store = cls(out, print_)
        manifest = store.folder / MANIFEST
        if manifest.is_file():
            n = sum(1 for _ in store._files("run-"))
            if not resume:
                raise EvaluationError(
                    f"{out}: holds {n} finished run(s) of an earlier evaluation: add --resume "
                    f"to continue it, or give another --out (or remove {store.folder})")
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))["fingerprint"]
            except (OSError, ValueError, KeyError, TypeError) as exc:
                raise EvaluationError(f"{manifest}: unreadable ({exc}): cannot resume; give "
                                      "another --out") from None
            differ = [k for k in print_ if old.get(k) != print_[k]]
            if differ:
                raise EvaluationError(
                    f"{out}: its {n} run(s) were made with another {', '.join(differ)}: cannot "
                    f"resume; give another --out (or remove {store.folder})")
        else:
            store.folder.mkdir(parents=True, exist_ok=True)
            _write(manifest, {"format": FORMAT, "fingerprint": print_})
        return store

    def runs(self) -> dict[str, RunResult]:
        """The finished runs, by run key."""
        out: dict[str, RunResult] = {}
        for f in self._files("run-"):
            d = _read(f)
            out[d["key"]] = _run_from(d["result"])
        return out

    def builds(self) -> dict[str, Built]:
        """The scenario builds' accounts, by source key."""
        out: dict[str, Built] = {}
        for f in self._files("build-"):
            d = _read(f)
            out[d["key"]] = _built_from(d["built"])
        return out

    def put_run(self, spec: RunSpec, result: RunResult) -> None:
        key = run_key(spec)
        _write(self.folder / f"run-{key}.json", {"key": key, "result": _plain(asdict(result))})

    def put_build(self, built: Built) -> None:
        key = source_key(built.source)
        _write(self.folder / f"build-{key}.json", {"key": key, "built": _plain(asdict(built))})

    def _files(self, prefix: str) -> Iterator[Path]:
        return iter(sorted(self.folder.glob(f"{prefix}*.json")))



def _write(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, allow_nan=True) + "\n", encoding="utf-8")
    os.replace(tmp, path)  # atomic: a reader (or a resume) never sees half a run


def _read(path: Path) -> dict[str, Any]:
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(d, dict) or "key" not in d:
            raise ValueError("not a stored run")
        return d
    except (OSError, ValueError) as exc:
        raise EvaluationError(f"{path}: unreadable ({exc}); remove it to run it again") from None


def plain(value: Any, leaf: Callable[[Any], Any]) -> Any:
    """``value`` with its dicts (keys as strings), lists and tuples rebuilt, and every other
    value through ``leaf`` (the report's JSON and the store's differ only there)."""
    if isinstance(value, dict):
        return {str(k): plain(v, leaf) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v, leaf) for v in value]
    return leaf(value)


def _stored(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return {"__ndarray__": value.tolist(), "dtype": str(value.dtype)}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def _plain(value: Any) -> Any:
    return plain(value, _stored)


def _array(value: Any) -> Any:
    if isinstance(value, dict) and "__ndarray__" in value:
        return np.asarray(value["__ndarray__"], dtype=value["dtype"])
    return value


def _run_from(d: dict[str, Any]) -> RunResult:
    try:
        inten = d.get("intentionality")
        return RunResult(
            Source(**d["source"]), d["scenario"], int(d["seed"]), float(d["level"]),
            {k: float(v) for k, v in d["metrics"].items()}, float(d["robot_s"]),
            float(d["wall_s"]), float(d["cpu_s"]), int(d["pose_samples"]),
            float(d["peak_rss_mb"]), int(d["pid"]), _array(d.get("plan_times")),
            None if inten is None else {k: _array(v) for k, v in inten.items()},
            d.get("truth", ""), float(d.get("job_wall_s", 0.0)),
            None if d.get("drivers") is None else tuple(map(str, d["drivers"])),
            None if d.get("mute_threshold") is None else float(d["mute_threshold"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise EvaluationError(f"a stored run is malformed ({exc}); remove it to run it "
                              "again") from None


def _built_from(d: dict[str, Any]) -> Built:
    try:
        return Built(Source(**d["source"]), Path(d["path"]), d["name"], int(d["seed"]),
                     float(d["duration_s"]), float(d["build_s"]), float(d["cpu_s"]),
                     d.get("truth", "generator"), bool(d.get("tracked_head", False)))
    except (KeyError, TypeError, ValueError) as exc:
        raise EvaluationError(f"a stored scenario build is malformed ({exc})") from None
