"""A small eica node for the zenoh tests, run as a child process.

Prints one JSON object per line on stdout: ``ready``, ``presence`` changes,
received messages. Stops cleanly (closing its session) on SIGTERM or SIGINT.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time

import anyio
import structlog

from eica_async import Codec, Message, Sample
from transports.zenoh import ZenohSettings, ZenohTransport


def emit(**event: object) -> None:
    print(json.dumps(event), flush=True)


async def run(args: argparse.Namespace) -> None:
    settings = ZenohSettings.from_mapping(json.loads(args.settings), "<argv>")
    transport = ZenohTransport(settings, Codec())
    await transport.start()
    try:
        if args.presence:
            transport.declare_presence(args.presence)
        if args.watch:
            transport.watch_presence(
                args.watch, lambda name, alive: emit(event="presence", name=name, alive=alive,
                                                     t=time.monotonic()))
        if args.subscribe:
            def on_msg(key: str, msg: Message) -> None:
                stamp = msg.stamp if isinstance(msg, Sample) else None
                values = dict(msg.values) if isinstance(msg, Sample) else None
                emit(event="msg", key=key, stamp=stamp, values=values, t=time.monotonic(),
                     stats=transport.counters())
            subscribe = transport.subscribe_inline if args.inline else transport.subscribe
            subscribe(args.subscribe, on_msg)
        if args.echo:
            src, dst = args.echo.split("=")
            transport.subscribe(src, lambda _k, msg: transport.publish(dst, msg))
        emit(event="ready")
        async with anyio.create_task_group() as tg:
            if args.publish:
                tg.start_soon(publish, transport, args.publish, args.rate)
            with anyio.open_signal_receiver(signal.SIGTERM, signal.SIGINT) as signals:
                async for _ in signals:
                    tg.cancel_scope.cancel()
                    break
    finally:
        await transport.aclose()
        emit(event="closed")


async def publish(transport: ZenohTransport, key: str, rate: float) -> None:
    i = 0
    start = time.monotonic()
    while True:
        i += 1
        transport.publish(key, Sample(stamp=float(i), values={"i": float(i)}))
        await anyio.sleep(max(0.0, start + i / rate - time.monotonic()))


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--settings", default="{}", help="[transport.zenoh] table as JSON")
    parser.add_argument("--presence")
    parser.add_argument("--watch")
    parser.add_argument("--subscribe")
    parser.add_argument("--inline", action="store_true",
                        help="--subscribe with an arrival handler (on zenoh's thread)")
    parser.add_argument("--echo", help="SRC=DST: republish messages from SRC on DST")
    parser.add_argument("--publish")
    parser.add_argument("--rate", type=float, default=50.0)
    args = parser.parse_args()
    structlog.configure(logger_factory=structlog.PrintLoggerFactory(sys.stderr))
    anyio.run(run, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
