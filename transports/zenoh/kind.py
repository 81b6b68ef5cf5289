"""What the runtime asks the zenoh transport as a kind of transport (``transport.kind =
"zenoh"``): its settings table, its construction, endpoints, the router and whether a node
found anyone. The session itself (publish, subscribe, presence) is ``transport.py``.
"""

from __future__ import annotations

import dataclasses
from abc import abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import anyio
import zenoh

from eica_async import Codec, EicaError, Transport

from .settings import ZenohSettings

#: zenoh's own lease when the config sets none (ms)
ZENOH_LEASE_MS = 10_000


class ZenohKind(Transport):
    """The class-level side of ``ZenohTransport``."""

    crosses_processes: ClassVar[bool] = True
    Settings: ClassVar[type | None] = ZenohSettings
    settings: ZenohSettings

    @classmethod
    def settings_from_table(cls, table: Mapping[str, Any], file: str,
                            path: str) -> ZenohSettings:
        # its own reader: endpoints, TLS files and the ACL's cross-references are checked
        # beyond what a field's type says, and zenoh itself is asked to accept the result
        return ZenohSettings.from_mapping(table, file, path)

    @classmethod
    def from_settings(cls, settings: Any, codec: Codec) -> Transport:
        return cls(settings, codec)  # type: ignore[call-arg]

    @classmethod
    def with_endpoints(cls, settings: Any, listen: Sequence[str] | None,
                       connect: Sequence[str] | None) -> ZenohSettings:
        out: ZenohSettings = settings
        if listen is not None:
            out = dataclasses.replace(out, listen=tuple(listen))
        if connect is not None:
            out = dataclasses.replace(out, connect=tuple(connect))
        return out

    @classmethod
    def reach(cls, settings: Any) -> str:
        connect = list(settings.connect)
        if connect:
            return f"the router or peers at {', '.join(connect)}"
        if settings.multicast_scouting:
            return "peers found by multicast scouting"
        return "no endpoint (transport.zenoh.connect is empty, multicast scouting off)"

    @classmethod
    def router_command(cls, settings: Any, config_path: str,
                       endpoints: Sequence[str]) -> tuple[list[str], list[str]]:
        listen = list(endpoints) or list(settings.connect)
        if not listen:
            raise EicaError(f"{config_path}: --router needs an endpoint (or "
                            "transport.zenoh.connect)")
        words = ["router", "--config", config_path]
        for endpoint in listen:
            words += ["--listen", endpoint]
        return words, listen

    @property
    @abstractmethod
    def session(self) -> zenoh.Session: ...

    async def check_reach(self) -> str | None:
        """A lease after the session opened: a warning when no router and no peer was found
        (a router not started, a wrong endpoint)."""
        lease_s = (self.settings.lease_ms or ZENOH_LEASE_MS) / 1000.0
        await anyio.sleep(lease_s)
        info = self.session.info
        if list(info.routers_zid()) or list(info.peers_zid()):
            return None
        connect = ", ".join(self.settings.connect) or "(no endpoint)"
        return (f"no router or peer found within the lease ({lease_s:g} s) at {connect}: "
                "is `eica router` running there? (or launch with --router)")
