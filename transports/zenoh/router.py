"""A zenoh router for multi-machine swarms: ``eica router [--listen ENDPOINT]``.

Nodes on every machine connect to the router's endpoint (peer mode, explicit
endpoints, no multicast scouting); the router forwards liveliness and routes
traffic, and the peers' gossip lets them open direct links to each other's
listeners. The router takes the same ``[transport.zenoh]`` keys as the nodes
(lease, TLS, access control), so one config describes the whole network.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import anyio
import anyio.abc
import zenoh

from eica_async import TransportError, get_logger

from .settings import ZenohSettings
from .transport import runtime_defaults

log = get_logger(__name__)

#: loopback only unless told otherwise: a router must be opened to the network on purpose
DEFAULT_LISTEN = ("tcp/127.0.0.1:7447",)
#: zenoh keys a router gets unless its config sets them. zenoh's ``open`` waits
#: ``scouting/delay`` (500 ms by default) before it returns, and the nodes of a launch
#: wait for the router; a router connects to no one, it has nothing to wait for (its open
#: took 0.50 s, now under 0.01 s).
ROUTER_EXTRA = {"scouting/delay": 0}


def router_settings(base: ZenohSettings | None = None,
                    listen: Sequence[str] = ()) -> ZenohSettings:
    """``base`` (a node config's settings) turned into a router's: listen, connect nowhere."""
    base = base or ZenohSettings()
    return dataclasses.replace(base, mode="router", connect=(),
                               listen=tuple(listen) or DEFAULT_LISTEN,
                               extra={**ROUTER_EXTRA, **base.extra})


async def serve_router(settings: ZenohSettings, on_ready: Callable[[str], None] | None = None,
                       *, task_status: anyio.abc.TaskStatus[str] = anyio.TASK_STATUS_IGNORED,
                       ) -> None:
    """Run a router session until cancelled, then close it (shielded, bounded)."""
    if settings.mode != "router":
        raise TransportError(f"a router needs mode 'router', not {settings.mode!r}")
    config = settings.to_zenoh_config()
    runtime_defaults()  # a router holds a link to every node: the most to lose from a stall
    try:
        session = await anyio.to_thread.run_sync(zenoh.open, config)
    except zenoh.ZError as exc:
        raise TransportError(f"cannot open the router on {list(settings.listen)}: {exc}") from exc
    try:
        zid = str(session.zid())
        log.info("router listening", zid=zid, listen=list(settings.listen))
        if on_ready is not None:
            on_ready(zid)
        task_status.started(zid)
        await anyio.sleep_forever()
    finally:
        # Shielded: we are being cancelled (Ctrl-C), and an open session can hang the exit.
        with anyio.CancelScope(shield=True), anyio.move_on_after(1.5):
            await anyio.to_thread.run_sync(session.close)  # type: ignore[no-untyped-call]
