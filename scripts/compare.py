#!/usr/bin/env python3
"""Run an ``eica bench`` side by side on an older commit and on this tree: alternating runs,
medians, and the ratio of each figure (this tree over the base).

    python3 scripts/compare.py gaze --base 4d1755a --runs 3
    python3 scripts/compare.py replay --base main --base-dir /work/wt/base
    python3 scripts/compare.py servo-line --base-bench bus --base 4d1755a

``--base-bench`` names the bench in the base tree where it had another name (the servo
line's bench was ``eica bench bus`` before decision 0141).
    python3 scripts/compare.py levels --base 4d1755a --base-dir /work/wt/base

``levels`` is not a bench: it times ``eica evaluate --levels --jobs 2`` (the six noise-free
runs) in each tree and reads Table I's means off its last line (``wall_s`` is the command's
wall time, ``report_wall_s`` the report's own figure for its runs).

The base commit is checked out in a git worktree (``--base-dir``, default a temporary one)
with its own venv, built by ``pip install -e .`` as the README says (the first build of the
native core takes minutes); an existing ``--base-dir`` at that commit is reused as it is.
This tree runs with its own ``.venv`` (``--venv``). Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent


def _run(cmd: list[str], cwd: Path, timeout: float) -> str:
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          check=False)
    if done.returncode != 0:
        raise SystemExit(f"compare: {' '.join(cmd)} (in {cwd}) failed: {done.stderr.strip()}")
    return done.stdout


def base_tree(commit: str, where: Path | None) -> Path:
    """A worktree of ``commit`` with a built venv: ``where`` if it already is one."""
    sha = _run(["git", "rev-parse", "--verify", f"{commit}^{{commit}}"], REPO, 60).strip()
    if where is None:
        where = Path(tempfile.mkdtemp(prefix="eica-base-")) / "tree"
    if (where / ".git").exists():
        head = _run(["git", "rev-parse", "HEAD"], where, 60).strip()
        if head != sha:
            raise SystemExit(f"compare: {where} is at {head[:10]}, not {sha[:10]}")
    else:
        _run(["git", "worktree", "add", "--detach", str(where), sha], REPO, 300)
    if not (where / ".venv" / "bin" / "eica").exists():
        print(f"compare: building {sha[:10]} in {where} ...", file=sys.stderr)
        _run([sys.executable, "-m", "venv", ".venv"], where, 600)
        _run([".venv/bin/pip", "install", "-q", "-e", "."], where, 3600)
    return where


def numbers(obj: Any, prefix: str = "") -> dict[str, float]:
    """The numeric leaves of a JSON object, keys joined with '.'."""
    out: dict[str, float] = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.update(numbers(v, f"{prefix}{k}."))
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        out[prefix[:-1]] = float(obj)
    return out


def bench(tree: Path, venv: Path, name: str, extra: list[str], timeout: float
          ) -> dict[str, float]:
    out = _run([str(venv / "bin" / "eica"), "bench", name, "--json", *extra], tree, timeout)
    return numbers(json.loads(out.strip().splitlines()[-1]))


_TABLE = re.compile(r"in ([0-9.]+) s; mutual gaze ([0-9.]+)% .*toward instructor ([0-9.]+)% .*"
                    r"mutual attention ([0-9.]+)%")


def levels(tree: Path, venv: Path, extra: list[str], timeout: float) -> dict[str, float]:
    """Wall time and Table I means of ``eica evaluate --levels`` (noise-free runs only)."""
    with tempfile.TemporaryDirectory(prefix="eica-levels-") as out:
        t0 = time.perf_counter()
        done = subprocess.run(
            [str(venv / "bin" / "eica"), "evaluate", "--levels", "--jobs", "2", "--no-progress",
             "--out", out, *extra], cwd=tree, capture_output=True, text=True, timeout=timeout,
            check=False)
        wall = time.perf_counter() - t0
    found = _TABLE.search(done.stdout)
    if done.returncode != 0 or found is None:
        raise SystemExit(f"compare: eica evaluate --levels (in {tree}) failed: "
                         f"{(done.stderr or done.stdout).strip()[-2000:]}")
    run_s, mg, toward, ma = (float(x) for x in found.groups())
    return {"wall_s": wall, "report_wall_s": run_s, "mutual_gaze_mean": mg,
            "gaze_toward_instructor_mean": toward, "mutual_attention_mean": ma}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bench", help="the eica bench to run (gaze, replay, bus, ...), or levels")
    ap.add_argument("--base", default="main", help="commit to compare with (default main)")
    ap.add_argument("--base-dir", type=Path, help="worktree of the base to make or reuse")
    ap.add_argument("--venv", type=Path, default=REPO / ".venv", help="this tree's venv")
    ap.add_argument("--base-bench", help="the bench's name in the base tree, if it differs")
    ap.add_argument("--runs", type=int, default=3, help="runs of each tree (default 3)")
    ap.add_argument("--timeout", type=float, default=1800.0, help="s per bench run")
    ap.add_argument("extra", nargs="*", help="arguments after --json for the bench")
    args = ap.parse_args()
    if args.runs < 1:
        ap.error("--runs must be >= 1")
    base = base_tree(args.base, args.base_dir)
    runs: dict[str, list[dict[str, float]]] = {"base": [], "this": []}
    for i in range(args.runs):
        # alternating, base first then this tree, so a load that drifts hits both alike
        for label, tree, venv, name in (
                ("base", base, base / ".venv", args.base_bench or args.bench),
                ("this", REPO, args.venv, args.bench)):
            t0 = time.monotonic()
            runs[label].append(levels(tree, venv, args.extra, args.timeout)
                               if args.bench == "levels" else
                               bench(tree, venv, name, args.extra, args.timeout))
            shown = "" if args.bench != "levels" else " " + json.dumps(runs[label][-1])
            print(f"compare: run {i + 1}/{args.runs} {label}: {time.monotonic() - t0:.0f} s"
                  f"{shown}", file=sys.stderr)
    med = {label: {k: statistics.median(r[k] for r in rs) for k in rs[0]}
           for label, rs in runs.items()}
    ratio = {k: med["this"][k] / v for k, v in med["base"].items()
             if k in med["this"] and v != 0.0}
    head = _run(["git", "rev-parse", "--short", "HEAD"], REPO, 60).strip()
    base_sha = _run(["git", "rev-parse", "--short", "HEAD"], base, 60).strip()
    print(json.dumps({"bench": args.bench, "runs": args.runs, "base": base_sha, "this": head,
                      "median_base": med["base"], "median_this": med["this"],
                      "ratio_this_over_base": ratio}, indent=1))


if __name__ == "__main__":
    main()
