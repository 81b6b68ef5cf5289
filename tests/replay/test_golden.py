"""The golden recordings: valid, current (replay identical), and what they show."""

from __future__ import annotations

import math

import pytest
from mcap.reader import make_reader

from eica_async.record import read_entries

from .conftest import ReplayThrough
from .golden import GOLDEN

REGENERATE = "regenerate after an intended change: .venv/bin/python tests/data/make_golden.py"
# Bit for bit on a CPU like the recorder's; on another, numpy's SIMD kernels (AVX2 against
# AVX-512) round the last bits differently: measured 9e-16 at most over the gaze golden's
# outputs (`eica replay --diff`: max_float_difference), with every other value the same.
FLOAT_TOLERANCE = 1e-9


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_golden_is_small_valid_mcap(name: str) -> None:
    path = GOLDEN[name].path
    assert path.stat().st_size < 500_000
    with path.open("rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        n = sum(1 for _ in reader.iter_messages())
        summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert n == summary.statistics.message_count == len(read_entries(path)[0])


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_golden_replays_identically_in_virtual_time(name: str,
                                                    replay_through: ReplayThrough) -> None:
    out = replay_through(name)
    assert out.identical or out.within(FLOAT_TOLERANCE), \
        f"{name}: outputs changed ({out.diff()['first_divergence_topic']} first); {REGENERATE}"


def test_gaze_golden_outputs(replay_through: ReplayThrough) -> None:
    out = replay_through("gaze-builtin1-6s.mcap")
    head = out.head
    assert len(head) == 299  # Robot-Head's 50 Hz for 6 s, from its first tick (Setup's)
    norms = [math.hypot(*d) for d in head.direction]
    assert min(norms) == pytest.approx(1.0, abs=1e-6) and max(norms) == pytest.approx(1.0,
                                                                                      abs=1e-6)
    figures = out.behaviour()
    assert set(figures) >= {"mutual_gaze", "gaze_toward_instructor", "mutual_attention"}
    assert all(0.0 <= v <= 100.0 for v in figures.values())
    # the replay's figures are the recording's own (identical head poses)
    assert figures == out.behaviour(out.recorded)
    plans = out.plans
    # the integrator's 50 Hz, from its first cycle at 0.02 s
    assert len(plans.t) == 299 and set(plans.winner) - {""} <= set(plans.intentionality)
