"""A config names its transport by an installed entry point; the runtime knows none by name.

A third-party transport (``foo``, registered for these tests as an installed distribution
would be) gets its ``[transport.foo]`` table checked by its own ``Settings`` at load, with
the file and the key path in a one-line error, before anything runs.
"""

from __future__ import annotations

import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest

from eica_async import Codec, ConfigError, EicaError, load_config
from eica_async._cli.cli import in_one_process_if_virtual, main, with_endpoints
from eica_async._core import plugins, transport
from eica_async._core.swarm import make_transport

FOO = '''
import dataclasses
from typing import Any, ClassVar

from eica_async import Transport, require
from transports.inproc import InProcTransport


@dataclasses.dataclass(frozen=True, slots=True)
class FooSettings:
    #: how loud the foo is
    volume: int = 1
    channel: str = "a"

    def __post_init__(self) -> None:
        require(self.volume >= 0, "foo", "volume", "a volume >= 0", self.volume)


class FooTransport(InProcTransport):
    Settings: ClassVar[type | None] = FooSettings
    default: ClassVar[bool] = {default}

    @classmethod
    def from_settings(cls, settings: Any, codec: Any) -> "FooTransport":
        made = cls(codec)
        made.foo = settings
        return made
'''


def _install(where: Path, default: bool = False) -> None:
    """A distribution ``foo-transport`` with an ``eica.transports`` entry point ``foo``, and
    ``broken``, whose module is missing (a transport whose library is not installed)."""
    (where / "foo_transport.py").write_text(FOO.replace("{default}", str(default)))
    info = where / "foo_transport-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: foo-transport\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[eica.transports]\nfoo = foo_transport:FooTransport\n"
                                           "broken = no_such_transport_module:Nothing\n")


@pytest.fixture
def foo(tmp_path: Path) -> Iterator[Path]:
    _install(tmp_path)
    sys.path.insert(0, str(tmp_path))
    plugins.refresh()
    transport.forget()
    try:
        yield tmp_path
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("foo_transport", None)
        plugins.refresh()
        transport.forget()


def _config(where: Path, text: str) -> Path:
    path = where / "swarm.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_a_third_party_kind_is_built_from_its_checked_table(foo: Path) -> None:
    assert "foo" in transport.kinds()
    cfg = load_config(_config(foo, """
        [transport]
        kind = "foo"
        [transport.foo]
        volume = 3
    """))
    assert cfg.transport.resolved_kind == "foo"
    assert (cfg.transport.chosen.volume, cfg.transport.chosen.channel) == (3, "a")
    made = make_transport(cfg, Codec())
    assert type(made).__name__ == "FooTransport" and made.foo == cfg.transport.chosen  # type: ignore[attr-defined]


@pytest.mark.parametrize(("table", "key", "expected"), [
    ('volume = "loud"', "transport.foo.volume", "an integer"),
    ("volume = -1", "transport.foo.volume", "a volume >= 0"),
    ("speed = 2", "transport.foo.speed", "one of ['channel', 'volume']"),
])
def test_bad_settings_of_a_third_party_kind_name_the_file_and_key(
        foo: Path, table: str, key: str, expected: str) -> None:
    path = _config(foo, f'[transport]\nkind = "foo"\n[transport.foo]\n{table}\n')
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert (err.value.file, err.value.key) == (str(path), key)
    assert expected in str(err.value) and "\n" not in str(err.value)


def test_a_table_is_checked_even_when_its_kind_is_not_chosen(foo: Path) -> None:
    path = _config(foo, '[transport]\nkind = "inproc"\n[transport.foo]\nvolume = "x"\n')
    with pytest.raises(ConfigError, match=r"transport\.foo\.volume"):
        load_config(path)


def test_an_unknown_kind_names_the_key_and_the_installed_kinds(foo: Path) -> None:
    path = _config(foo, '[transport]\nkind = "carrier-pigeon"\n')
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert (err.value.file, err.value.key) == (str(path), "transport.kind")
    for kind in ("inproc", "zenoh", "foo"):
        assert kind in str(err.value)


def test_an_unknown_table_names_its_key(foo: Path) -> None:
    path = _config(foo, '[transport]\nkind = "foo"\n[transport.bar]\nx = 1\n')
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.key == "transport.bar" and "[transport.KIND]" in str(err.value)


@pytest.mark.parametrize(("text", "key"), [
    ('[transport]\nkind = "broken"\n', "transport.kind"),
    ('[transport.broken]\nx = 1\n', "transport.broken"),
])
def test_a_transport_that_cannot_be_imported_is_one_line_at_load(
        foo: Path, text: str, key: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_config(_config(foo, text))
    assert err.value.key == key and "no_such_transport_module" in str(err.value)
    assert "\n" not in str(err.value)
    # and it does not keep the others from loading: the default is still found
    assert load_config(_config(foo, "")).transport.resolved_kind == transport.default_kind()


def test_the_default_is_the_transport_that_says_so(foo: Path) -> None:
    cfg = load_config(_config(foo, '[swarm]\nrobot = "r"\n'))
    assert cfg.transport.kind is None
    assert cfg.transport.cls.default and not cfg.transport.cls.crosses_processes
    assert cfg.transport.resolved_kind == transport.default_kind()


def test_two_defaults_are_refused(tmp_path: Path) -> None:
    _install(tmp_path, default=True)
    sys.path.insert(0, str(tmp_path))
    plugins.refresh()
    transport.forget()
    try:
        with pytest.raises(EicaError, match="exactly one installed transport must be the default"):
            transport.default_kind()
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("foo_transport", None)
        plugins.refresh()
        transport.forget()


def test_a_kind_without_endpoints_or_router_says_so(
        foo: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _config(foo, '[transport]\nkind = "foo"\n')
    cfg = load_config(path)
    with pytest.raises(EicaError, match="no endpoints"):
        with_endpoints(cfg, ["tcp/127.0.0.1:0"], None)
    assert with_endpoints(cfg, None, None) is cfg
    assert in_one_process_if_virtual(cfg, True, None) is cfg  # it does not cross processes
    assert main(["launch", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "transport.kind is 'foo'" in err[0], err
    assert "crosses processes (installed: zenoh)" in err[0]


def test_the_zenoh_table_keeps_its_keys_and_the_overrides(tmp_path: Path) -> None:
    path = _config(tmp_path, """
        [transport]
        kind = "zenoh"
        [transport.zenoh]
        connect = ["tcp/127.0.0.1:7447"]
        lease_ms = 1000
    """)
    cfg = load_config(path)
    cls, settings = cfg.transport.cls, cfg.transport.chosen
    assert cls.crosses_processes and settings.lease_ms == 1000
    moved = with_endpoints(cfg, ["tcp/127.0.0.1:7500"], None).transport.chosen
    assert moved.listen == ("tcp/127.0.0.1:7500",) and moved.connect == settings.connect
    words, listen = cls.router_command(settings, str(path), [])
    assert listen == ["tcp/127.0.0.1:7447"]
    assert words[:3] == ["router", "--config", str(path)]
    local = in_one_process_if_virtual(cfg, True, None).transport
    assert not local.cls.crosses_processes and local.chosen.roundtrip
    with pytest.raises(ConfigError, match=r"transport\.zenoh\.lease_ms"):
        load_config(_config(tmp_path, '[transport]\nkind = "zenoh"\n[transport.zenoh]\n'
                                      "lease_ms = 0\n"))
