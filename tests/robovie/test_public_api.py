from __future__ import annotations

import pytest

import actors.robovie as pkg


def test_all_lists_exactly_the_public_names() -> None:
    # The package loads its names on first use (PEP 562): __all__ is what it resolves.
    lazy = set(pkg._WHERE)
    assert set(pkg.__all__) == lazy
    assert sorted(pkg.__all__) == sorted(set(pkg.__all__))
    for name in pkg.__all__:
        assert getattr(pkg, name) is not None
    public = {n for n in vars(pkg) if not n.startswith("_")} - {"annotations", "importlib",
                                                              "TYPE_CHECKING", "Any"}
    modules = {n for n in public if type(getattr(pkg, n)).__name__ == "module"}
    assert public - modules <= lazy


def test_bench_returns_the_documented_keys_and_positive_figures() -> None:
    from actors.robovie import bench
    from actors.robovie.model import RobovieModel

    model = RobovieModel.load()
    assert bench.virtual_cycles_per_s(model, cycles=50, repeats=2) > 0
    p99, transfer = bench.command_to_servo_us(model, cycles=20)
    assert p99 > 0 and transfer == pytest.approx(69 * 10 / model.servo_line.baud * 1e6)
