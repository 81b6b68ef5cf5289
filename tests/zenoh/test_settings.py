"""``[transport.zenoh]`` validation and the zenoh config it produces."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from eica_async import ConfigError
from transports.zenoh import HandoffSizes, TlsSettings, ZenohSettings
from transports.zenoh.settings import PEER_SCOUTING_DELAY_MS

pytestmark = pytest.mark.zenoh


def zget(settings: ZenohSettings, key: str) -> object:
    return json.loads(settings.to_zenoh_config().get_json(key))


def test_defaults_are_loopback_peer_without_multicast() -> None:
    s = ZenohSettings.from_mapping({}, "node.toml")
    assert s == ZenohSettings()
    assert zget(s, "mode") == "peer"
    assert zget(s, "listen/endpoints") == ["tcp/127.0.0.1:0"]
    assert zget(s, "connect/endpoints") == []
    assert zget(s, "scouting/multicast/enabled") is False


@pytest.fixture
def certs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Empty stand-ins for the certificate files (settings check that they exist), in the
    working directory, where a config that is not a file reads relative paths from."""
    for name in ("ca.pem", "c.pem", "n.pem", "n.key"):
        (tmp_path / name).write_text("")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_a_full_table_maps_to_zenoh_keys(certs: Path) -> None:
    ca, cert, key = (str(certs / n) for n in ("ca.pem", "n.pem", "n.key"))
    s = ZenohSettings.from_mapping({
        "mode": "client", "connect": ["tls/robot.local:7447"], "listen": [],
        "multicast_scouting": True, "lease_ms": 1000, "keep_alive": 4,
        "tls": {"root_ca": ca, "certificate": cert, "private_key": key, "mutual": True},
        "access_control": {"enabled": True, "default_permission": "deny", "rules": [],
                           "subjects": [], "policies": []},
        "handoff": {"sensor": 64},
        "extra": {"transport/unicast/lowlatency": False},
    }, "node.toml")
    assert s.tls == TlsSettings(ca, cert, key, mutual=True)
    assert s.handoff == HandoffSizes(sensor=64)
    assert zget(s, "mode") == "client"
    assert zget(s, "transport/link/tx/lease") == 1000
    tls = zget(s, "transport/link/tls")
    assert isinstance(tls, dict)
    assert tls["root_ca_certificate"] == ca
    assert tls["listen_certificate"] == tls["connect_certificate"] == cert
    assert tls["listen_private_key"] == tls["connect_private_key"] == key
    assert tls["enable_mtls"] is True
    acl = zget(s, "access_control")
    assert isinstance(acl, dict) and acl["enabled"] is True


@pytest.mark.parametrize(("table", "key", "expected"), [
    ({"mode": "hub"}, "transport.zenoh.mode", "one of peer, client, router"),
    ({"connect": "tcp/1.2.3.4:7447"}, "transport.zenoh.connect", "a list of endpoints"),
    ({"lease_ms": 0}, "transport.zenoh.lease_ms", "a positive integer"),
    ({"lease_ms": True}, "transport.zenoh.lease_ms", "a positive integer"),
    ({"multicast_scouting": "yes"}, "transport.zenoh.multicast_scouting", "true or false"),
    ({"tls": {"certificate": "c.pem"}}, "transport.zenoh.tls.root_ca", "root CA"),
    ({"tls": {"root_ca": "ca.pem", "certificate": "c.pem"}}, "transport.zenoh.tls.private_key",
     "together"),
    ({"tls": {"root_ca": "ca.pem", "mutual": True}}, "transport.zenoh.tls.certificate",
     "mutual"),
    ({"tls": {"root_ca": "no-such-ca.pem"}}, "transport.zenoh.tls.root_ca",
     "an existing file (a relative path is read from"),
    ({"handoff": {"sensor": -1}}, "transport.zenoh.handoff.sensor", "a positive integer"),
    ({"handoff": {"video": 3}}, "transport.zenoh.handoff.video", "a known key"),
    ({"lease": 1000}, "transport.zenoh.lease", "a known key"),
    ({"extra": {"transport/link/tx/lease": "soon"}}, "transport.zenoh",
     "a configuration zenoh accepts"),
])
def test_errors_name_the_file_the_key_and_what_was_expected(
        table: dict[str, object], key: str, expected: str, certs: Path) -> None:
    with pytest.raises(ConfigError) as err:
        ZenohSettings.from_mapping(table, "configs/two.toml")
    assert err.value.file == "configs/two.toml"
    assert err.value.key == key
    assert expected in err.value.expected
    assert str(err.value).startswith(f"configs/two.toml: {key}: expected")


def test_key_prefix_is_used_in_errors() -> None:
    with pytest.raises(ConfigError, match=r"groups\.arm\.zenoh\.mode"):
        ZenohSettings.from_mapping({"mode": 3}, "x.toml", "groups.arm.zenoh")


def test_relative_certificate_paths_are_read_from_the_config_folder(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / "robot"
    (folder / "certs").mkdir(parents=True)
    (folder / "certs" / "ca.pem").write_text("")
    config = folder / "node.toml"
    config.write_text("")
    monkeypatch.chdir(tmp_path)  # not the config's folder
    s = ZenohSettings.from_mapping({"tls": {"root_ca": "certs/ca.pem"}}, str(config))
    assert s.tls is not None and s.tls.root_ca == str(folder / "certs" / "ca.pem")


def test_a_router_does_not_wait_for_scouting_unless_its_config_says_so() -> None:
    from transports.zenoh.router import router_settings

    # zenoh's open waits scouting/delay (500 ms) by default; a launch's nodes wait on it.
    assert zget(router_settings(ZenohSettings()), "scouting/delay") == 0
    # A peer waits at most PEER_SCOUTING_DELAY_MS for its peers (zenoh's own race: 0165).
    assert zget(ZenohSettings(), "scouting/delay") == PEER_SCOUTING_DELAY_MS
    assert zget(ZenohSettings(mode="client"), "scouting/delay") is None
    assert zget(ZenohSettings(extra={"scouting/delay": 40}), "scouting/delay") == 40
    own = ZenohSettings(extra={"scouting/delay": 250})
    assert zget(router_settings(own), "scouting/delay") == 250
