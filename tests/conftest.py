"""Settings for the whole suite."""

from __future__ import annotations

from hypothesis import settings

# Deterministic and unhurried: the same examples on every run and machine (a failure is
# reproducible from the log), and no per-example deadline, which a shared, noisy machine's
# pauses of tens of ms would trip at random. pytest-timeout still bounds every test.
settings.register_profile("eica", derandomize=True, deadline=None, database=None)
settings.load_profile("eica")
