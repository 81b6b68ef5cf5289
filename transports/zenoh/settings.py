"""Zenoh session settings, read from a node config's ``[transport.zenoh]`` table.

Defaults are the safe ones for a robot on a shared network: peer mode, a
loopback-only listener, no multicast scouting (peers connect to explicit
endpoints), zenoh's own 10 s lease. TLS and access control are switched on by
keys, never implicitly.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from typing import Any

import zenoh

from eica_async import ConfigError, QoS, TransportError
from eica_async.lowlevel import resolve

MODES = ("peer", "client", "router")


@dataclasses.dataclass(frozen=True, slots=True)
class TlsSettings:
    """Certificate paths (PEM). With ``mutual`` both ends present a certificate."""

    root_ca: str
    certificate: str | None = None
    private_key: str | None = None
    mutual: bool = False
    verify_name_on_connect: bool = True


@dataclasses.dataclass(frozen=True, slots=True)
class HandoffSizes:
    """Capacity of the receive hand-off queue per QoS class (messages).

    Control and reflex traffic is rare but must not be lost behind a sensor
    flood, so its queues are larger; sensor data is replaced by newer data anyway.
    """

    sensor: int = 1024      # messages: sensors and states (newer data replaces them)
    default: int = 4096     # messages: percepts, actions, traces, status
    control: int = 16384    # messages: commands and control (never lost behind a flood)
    reflex: int = 16384     # messages: reflex and safety

    def of(self, qos: QoS) -> int:
        return int(getattr(self, qos.value))


CONNECT_RETRY = {"period_init_ms": 20, "period_max_ms": 1000, "period_increase_factor": 1.5}
#: how long a peer's ``zenoh.open`` waits, at most, for its peers' links and declarations
#: (``scouting/delay``; zenoh's default 500 ms). zenoh 1.10 sometimes misses that they are
#: all there when two peers connect to each other at once (its log: "Scouting delay elapsed
#: before start conditions are met"; 2 of 16 launches of the peer bench here) and waits
#: the whole delay; when it does not, the wait is 10-150 ms on a loaded machine
#: (decision 0165).
PEER_SCOUTING_DELAY_MS = 250
#: bytes: the largest payload a node with ``lowlatency = true`` publishes. That transport
#: does not fragment: a frame over the link's batch size (never below ~32 KiB on TCP) makes
#: the receiver close the link, losing what was in flight (decision 0149).
LOWLATENCY_MAX_PAYLOAD = 32_000
_LOWLATENCY_KEYS = ("transport/unicast/lowlatency", "transport/unicast/qos/enabled")
#: with ``lowlatency = true``: of two peers that learn of each other, only the one with the
#: greater zid dials; when both dialled at once, zenoh 1.10's low-latency transport lost
#: both links for good (decision 0149). ``extra`` can replace it.
LOWLATENCY_AUTOCONNECT = {"peer": {"to_router": "always", "to_peer": "greater-zid"}}


@dataclasses.dataclass(frozen=True, slots=True)
class ZenohSettings:
    """Between processes and machines, over eclipse-zenoh 1.x (docs/deployment.md)."""

    #: "peer", "client" or "router" (zenoh's session modes; nodes are peers)
    mode: str = "peer"
    #: endpoints to connect to, e.g. the router's ["tcp/192.168.10.1:7447"]
    connect: tuple[str, ...] = ()
    #: endpoints to listen on; loopback only unless told otherwise
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    #: find peers by multicast (off: only the explicit endpoints)
    multicast_scouting: bool = False
    #: ms: how long a silent link counts as alive; unset: zenoh's default (10 000 ms)
    lease_ms: int | None = None
    #: keep-alives per lease; unset: zenoh's default (4)
    keep_alive: int | None = None
    #: [transport.zenoh.tls]: root_ca, certificate, private_key (PEM files), mutual
    tls: TlsSettings | None = None
    #: [transport.zenoh.access_control]: zenoh's ACL table, as zenoh takes it
    access_control: Mapping[str, Any] | None = None
    #: messages: the receive hand-off queue per QoS class
    handoff: HandoffSizes = HandoffSizes()
    drain_batch: int = 512               # messages per loop callback before yielding
    presence_keyexpr: str = "eica/**"    # the liveliness space ``peers()`` tracks
    sequence_numbers: bool = True        # attach (sender, seq) so receivers count gaps
    #: zenoh's low-latency unicast transport (QoS off: no priorities, no express, no
    #: batching, payloads of at most 32,000 bytes; docs/deployment.md)
    lowlatency: bool = False
    #: any other zenoh config key -> value ("connect/retry" = {...})
    extra: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], file: str = "<config>",
                     key_prefix: str = "transport.zenoh") -> ZenohSettings:
        """Validate a ``[transport.zenoh]`` table; errors name the file and key path."""
        reader = _Reader(data, file, key_prefix)
        settings = cls(
            mode=reader.choice("mode", MODES, "peer"),
            connect=reader.endpoints("connect", ()),
            listen=reader.endpoints("listen", ("tcp/127.0.0.1:0",)),
            multicast_scouting=reader.boolean("multicast_scouting", False),
            lease_ms=reader.positive_int("lease_ms", None),
            keep_alive=reader.positive_int("keep_alive", None),
            tls=_tls(reader.table("tls"), file, f"{key_prefix}.tls"),
            access_control=_access_control(reader.table("access_control"), file,
                                           f"{key_prefix}.access_control"),
            handoff=_handoff(reader.table("handoff"), file, f"{key_prefix}.handoff"),
            drain_batch=reader.positive_int("drain_batch", 512) or 512,
            presence_keyexpr=reader.string("presence_keyexpr", "eica/**"),
            sequence_numbers=reader.boolean("sequence_numbers", True),
            lowlatency=reader.boolean("lowlatency", False),
            extra=reader.table("extra") or {},
        )
        reader.reject_unknown()
        _check_lowlatency(settings, file, key_prefix)
        try:
            settings.to_zenoh_config()
        except TransportError as exc:
            raise ConfigError(file, key_prefix, "a configuration zenoh accepts", str(exc)) from exc
        return settings

    def to_zenoh_config(self) -> zenoh.Config:
        """The zenoh ``Config`` these settings describe (raises ``TransportError``)."""
        entries: list[tuple[str, Any]] = [
            ("mode", self.mode),
            ("connect/endpoints", list(self.connect)),
            ("listen/endpoints", list(self.listen)),
            ("scouting/multicast/enabled", self.multicast_scouting),
        ]
        if self.lease_ms is not None:
            entries.append(("transport/link/tx/lease", self.lease_ms))
        if self.keep_alive is not None:
            entries.append(("transport/link/tx/keep_alive", self.keep_alive))
        if self.tls is not None:
            entries.extend(_tls_entries(self.tls))
        if self.access_control is not None:
            entries.append(("access_control", dict(self.access_control)))
        if self.connect and "connect/retry" not in self.extra:
            # A node often starts before its router (eica launch starts them together):
            # retry after 20 ms, then up to every second (zenoh's own: 1 s growing to 4 s,
            # which left nodes idle for seconds after the router was up; a first retry
            # after 100 ms cost a launch 0.1 s when its node asked a few ms too early).
            entries.append(("connect/retry", CONNECT_RETRY))
        if self.lowlatency:
            entries += [(_LOWLATENCY_KEYS[0], True), (_LOWLATENCY_KEYS[1], False)]
            if "scouting/gossip/autoconnect_strategy" not in self.extra:
                entries.append(("scouting/gossip/autoconnect_strategy", LOWLATENCY_AUTOCONNECT))
        if self.mode == "peer" and "scouting/delay" not in self.extra:
            entries.append(("scouting/delay", PEER_SCOUTING_DELAY_MS))
        entries.extend(self.extra.items())
        config = zenoh.Config()
        for path, value in entries:
            try:
                config.insert_json5(path, json.dumps(value))
            except zenoh.ZError as exc:
                raise TransportError(f"zenoh config {path} = {value!r}: {exc}") from exc
        return config


def _check_lowlatency(settings: ZenohSettings, file: str, prefix: str) -> None:
    """One key turns the low-latency transport on: ``lowlatency = true`` (it also turns
    QoS off, which zenoh requires, and bounds the payload, which zenoh does not check)."""
    for key in _LOWLATENCY_KEYS:
        if key not in settings.extra:
            continue
        value = settings.extra[key]
        turns_it_on = key == _LOWLATENCY_KEYS[0] and value is True
        if settings.lowlatency or turns_it_on:
            raise ConfigError(file, f"{prefix}.extra.{key}",
                              f"{prefix}.lowlatency = true instead (it sets this key)", value)


def _tls_entries(tls: TlsSettings) -> list[tuple[str, Any]]:
    base = "transport/link/tls"
    out: list[tuple[str, Any]] = [
        (f"{base}/root_ca_certificate", tls.root_ca),
        (f"{base}/enable_mtls", tls.mutual),
        (f"{base}/verify_name_on_connect", tls.verify_name_on_connect),
    ]
    if tls.certificate is not None and tls.private_key is not None:
        # The same identity serves both directions: a node both listens and connects.
        out += [
            (f"{base}/listen_certificate", tls.certificate),
            (f"{base}/listen_private_key", tls.private_key),
            (f"{base}/connect_certificate", tls.certificate),
            (f"{base}/connect_private_key", tls.private_key),
        ]
    return out


def _tls(data: Mapping[str, Any] | None, file: str, prefix: str) -> TlsSettings | None:
    if data is None:
        return None
    reader = _Reader(data, file, prefix)
    root_ca = reader.path("root_ca")
    if root_ca is None:
        raise ConfigError(file, f"{prefix}.root_ca", "the path of the root CA certificate (PEM)")
    tls = TlsSettings(
        root_ca=root_ca,
        certificate=reader.path("certificate"),
        private_key=reader.path("private_key"),
        mutual=reader.boolean("mutual", False),
        verify_name_on_connect=reader.boolean("verify_name_on_connect", True),
    )
    reader.reject_unknown()
    if (tls.certificate is None) != (tls.private_key is None):
        raise ConfigError(file, f"{prefix}.private_key", "certificate and private_key together")
    if tls.mutual and tls.certificate is None:
        raise ConfigError(file, f"{prefix}.certificate", "a certificate when mutual = true")
    return tls


_ACL_LISTS = ("rules", "subjects", "policies")


def _access_control(data: Mapping[str, Any] | None, file: str, prefix: str
                    ) -> Mapping[str, Any] | None:
    """zenoh's ACL table, passed as it is (zenoh checks each entry's fields and values).

    What zenoh only finds when the session opens, and then refuses to open, is
    checked here so the error names the key: once enabled, the three lists must all
    be there, and each policy may only name rule and subject ids that exist.
    """
    if data is None or data.get("enabled") is not True:
        return data
    for name in _ACL_LISTS:
        if not isinstance(data.get(name), list):
            raise ConfigError(file, f"{prefix}.{name}",
                              "a list (zenoh needs rules, subjects and policies once enabled)",
                              data.get(name))
    ids = {name: {e.get("id") for e in data[name] if isinstance(e, Mapping)}
           for name in ("rules", "subjects")}
    for i, policy in enumerate(data["policies"]):
        if not isinstance(policy, Mapping):
            raise ConfigError(file, f"{prefix}.policies[{i}]", "a table", policy)
        for name in ("rules", "subjects"):
            for ref in policy.get(name, ()):
                if ref not in ids[name]:
                    raise ConfigError(file, f"{prefix}.policies[{i}].{name}",
                                      f"ids from {prefix}.{name}", ref)
    return data


def _handoff(data: Mapping[str, Any] | None, file: str, prefix: str) -> HandoffSizes:
    if data is None:
        return HandoffSizes()
    reader = _Reader(data, file, prefix)
    default = HandoffSizes()
    sizes = {q.value: reader.positive_int(q.value, default.of(q)) for q in QoS}
    reader.reject_unknown()
    return HandoffSizes(**{k: v for k, v in sizes.items() if v is not None})


class _Reader:
    """Typed access to one table, remembering which keys were read."""

    def __init__(self, data: Mapping[str, Any], file: str, prefix: str) -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(file, prefix, "a table", data)
        self.data, self.file, self.prefix = data, file, prefix
        self.seen: set[str] = set()

    def _get(self, key: str) -> Any:
        self.seen.add(key)
        return self.data.get(key)

    def _fail(self, key: str, expected: str, got: object) -> ConfigError:
        return ConfigError(self.file, f"{self.prefix}.{key}", expected, got)

    def choice(self, key: str, options: tuple[str, ...], default: str) -> str:
        value = self._get(key)
        if value is None:
            return default
        if value not in options:
            raise self._fail(key, "one of " + ", ".join(options), value)
        return str(value)

    def string(self, key: str, default: str | None) -> Any:
        value = self._get(key)
        if value is None:
            return default
        if not isinstance(value, str) or not value:
            raise self._fail(key, "a non-empty string", value)
        return value

    def path(self, key: str) -> str | None:
        """An existing file; a relative path is read from the config's folder."""
        value = self.string(key, None)
        return None if value is None else resolve(value, self.file, f"{self.prefix}.{key}")

    def boolean(self, key: str, default: bool) -> bool:
        value = self._get(key)
        if value is None:
            return default
        if not isinstance(value, bool):
            raise self._fail(key, "true or false", value)
        return value

    def positive_int(self, key: str, default: int | None) -> int | None:
        value = self._get(key)
        if value is None:
            return default
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise self._fail(key, "a positive integer", value)
        return value

    def endpoints(self, key: str, default: tuple[str, ...]) -> tuple[str, ...]:
        value = self._get(key)
        if value is None:
            return default
        if not isinstance(value, list | tuple) or not all(
            isinstance(e, str) and "/" in e for e in value
        ):
            raise self._fail(key, "a list of endpoints like \"tcp/192.168.1.2:7447\"", value)
        return tuple(value)

    def table(self, key: str) -> Mapping[str, Any] | None:
        value = self._get(key)
        if value is None:
            return None
        if not isinstance(value, Mapping):
            raise self._fail(key, "a table", value)
        return value

    def reject_unknown(self) -> None:
        unknown = sorted(set(self.data) - self.seen)
        if unknown:
            raise self._fail(unknown[0], "a known key", unknown[0])
