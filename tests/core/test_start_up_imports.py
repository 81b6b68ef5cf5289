"""What a launcher and a node import before their first message (decision 0165): no
structlog until a line is kept, no ``importlib.metadata`` for the entry points."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest
from structlog.testing import capture_logs

from eica_async._core import logs, plugins

_LAUNCHER = """
import sys
from eica_async._cli.cli import build_parser, _components
from eica_async._cli.launch import NODE_MODULES
from eica_async._core import logs, plugins
import importlib
logs.configure_logging("warning")
build_parser(plugins=False)
registry = _components()
for name in NODE_MODULES:
    importlib.import_module(name)
import transports.zenoh.transport, transports.zenoh.router
registry.get("bench.peer_sender")
logs.get_logger("eica.test").info("dropped: below the level")
print("structlog" in sys.modules, "importlib.metadata" in sys.modules)
logs.get_logger("eica.test").bind(a=1).warning("kept", b=2)
print("structlog" in sys.modules)
"""


def test_a_launcher_and_its_nodes_import_no_structlog_until_a_line_is_kept() -> None:
    done = subprocess.run([sys.executable, "-c", _LAUNCHER], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.split("\n")[:2] == ["False False", "True"]
    # The kept line is structlog's, configured as configure_logging says (JSON: no terminal).
    line = [x for x in done.stderr.splitlines() if '"kept"' in x]
    assert len(line) == 1 and '"a": 1' in line[0] and '"b": 2' in line[0]
    assert '"level": "warning"' in line[0] and "dropped" not in done.stderr


def test_a_line_below_the_level_is_dropped_without_structlog(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(logs, "_threshold", 30)
    log = logs.get_logger("eica.test")
    assert log.info("below") is None and log.debug("below") is None
    assert log._real is None  # structlog was never asked
    with capture_logs() as lines:
        log.bind(actor="a").warning("kept", n=1)
        log.error("kept too")
        log.info("not this one")
    assert lines == [{"actor": "a", "n": 1, "event": "kept", "log_level": "warning"},
                     {"event": "kept too", "log_level": "error"}]


def test_unconfigured_every_line_goes_to_structlog(monkeypatch: pytest.MonkeyPatch) -> None:
    """A library's user who never configured logging gets every line, as from structlog."""
    monkeypatch.setattr(logs, "_threshold", 0)
    log = logs.get_logger("eica.test")
    with capture_logs() as lines:
        log.debug("fine detail")
        log.msg("structlog's own method")  # what Logger does not define is structlog's
    assert [x["event"] for x in lines] == ["fine detail", "structlog's own method"]


def _as_tuples(eps: tuple[plugins.Entry, ...] | list[plugins.Entry]) -> list[tuple[str, ...]]:
    return [(e.group, e.name, e.value) for e in eps]


def test_entry_points_are_the_ones_importlib_metadata_reads(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Two folders on the path, one distribution in both (the first shadows the second),
    # comments, blank lines and an egg-info among them.
    first, second = tmp_path / "a", tmp_path / "b"
    for where, value in ((first, "first_mod:thing"), (second, "second_mod:thing")):
        info = where / "eica_zz_probe-1.0.dist-info"
        info.mkdir(parents=True)
        (info / "METADATA").write_text("Metadata-Version: 2.1\nName: eica-zz-probe\n"
                                       "Version: 1.0\n")
        (info / "entry_points.txt").write_text(
            f"# a comment\n\n[eica.zz_probe]\nprobe = {value}\n  spaced =  m.n : o.p  \n")
    egg = second / "other_zz_probe.egg-info"
    egg.mkdir()
    (egg / "PKG-INFO").write_text("Metadata-Version: 1.1\nName: other-zz-probe\nVersion: 2\n")
    (egg / "entry_points.txt").write_text("[eica.zz_probe]\negged = x.y:z [extra]\n")
    monkeypatch.setattr(sys, "path", [str(first), str(second), *sys.path])
    plugins.refresh()
    try:
        ours = plugins.of("eica.zz_probe")
        theirs = tuple(entry_points(group="eica.zz_probe"))
        assert _as_tuples(ours) == [(e.group, e.name, e.value) for e in theirs]
        assert _as_tuples(ours) == [("eica.zz_probe", "probe", "first_mod:thing"),
                                    ("eica.zz_probe", "spaced", "m.n : o.p"),
                                    ("eica.zz_probe", "egged", "x.y:z [extra]")]
        # Every group this environment has, in the same order.
        def by_group(eps: list[plugins.Entry] | None) -> list[tuple[str, ...]]:
            return sorted(_as_tuples(eps or []), key=lambda e: e[0])  # stable: the dists' order

        assert by_group(plugins._read_path()) == by_group(plugins._read_metadata())
    finally:
        monkeypatch.undo()
        plugins.refresh()


def test_an_entry_point_loads_what_it_names() -> None:
    assert plugins.Entry("x", "os.path:join", "g").load() is __import__("os").path.join
    assert plugins.Entry("x", "os.path : join [extra]", "g").load() is \
        __import__("os").path.join
    assert plugins.Entry("x", "json", "g").load() is __import__("json")
    with pytest.raises(ValueError, match="malformed"):
        plugins.Entry("x", "not a value!", "g").load()
