"""``eica router``: a command plugin (entry point group ``eica.commands``); ``eica bench zenoh``
comes through ``eica.benches``.

Register with ``router = "transports.zenoh.cli:register"``.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from eica_async import run
from eica_async.commands import cancel_on_signals, die_with_parent

from .router import DEFAULT_LISTEN, router_settings, serve_router
from .settings import ZenohSettings


def register(subparsers: Any) -> None:
    router = subparsers.add_parser(
        "router", help="run a zenoh router (multi-machine swarms; loopback by default)")
    router.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                        help=f"endpoint to listen on, repeatable (default {DEFAULT_LISTEN[0]})")
    router.add_argument("--config", default=None,
                        help="take lease, TLS and access control from this swarm config")
    router.add_argument("--die-with-parent", type=int, default=None, metavar="PID",
                        help="stop (SIGTERM) when the parent process PID dies (eica launch "
                             "--router sets it)")
    router.set_defaults(func=cmd_router)


def base_settings(config_path: str | None) -> ZenohSettings | None:
    if config_path is None:
        return None
    from eica_async import load_config

    config = load_config(config_path)  # checks [transport.zenoh] as a node's load does
    settings = config.transport.settings.get("zenoh")  # none: zenoh's defaults
    return settings if isinstance(settings, ZenohSettings) else None


def cmd_router(args: argparse.Namespace) -> int:
    import anyio

    if args.die_with_parent is not None:
        die_with_parent(args.die_with_parent)
    settings = router_settings(base_settings(args.config), args.listen or ())

    def ready(zid: str) -> None:
        # One line on stdout so scripts (and tests) know when to start the nodes.
        print(json.dumps({"event": "router ready", "zid": zid, "listen": list(settings.listen)}),
              flush=True)

    async def main() -> None:
        async with anyio.create_task_group() as tg:
            await tg.start(cancel_on_signals, tg.cancel_scope)
            await serve_router(settings, ready)

    run(main)
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m transports.zenoh.cli router ...``: the commands before the entry point exists."""
    from eica_async.commands import build_parser, configure_logging

    parser = build_parser(plugins="router")
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    if "router" not in subs.choices:
        register(subs)
    args = parser.parse_args(argv)
    configure_logging(args.log_level, args.log_json)
    code: int = args.func(args)
    return code


if __name__ == "__main__":
    sys.exit(main())
