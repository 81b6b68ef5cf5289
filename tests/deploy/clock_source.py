"""A replay clock source for the tests: publishes ClockTick on eica/<robot>/clock/replay."""

from __future__ import annotations

import argparse
import json

import anyio

from eica_async import Bus, Codec, FollowedClock
from eica_async.record._follow import publish_ticks
from transports.zenoh import ZenohSettings, ZenohTransport


async def run(args: argparse.Namespace) -> None:
    transport = ZenohTransport(ZenohSettings.from_mapping(json.loads(args.settings)), Codec())
    await transport.start()
    try:
        clock = FollowedClock(args.speed)  # the replay's own time line, from args.start
        clock.follow(args.start)
        print(json.dumps({"event": "ready"}), flush=True)
        await publish_ticks(Bus(transport, args.robot), clock, args.speed, args.period * args.speed)
    finally:
        await transport.aclose()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--settings", default="{}")
    parser.add_argument("--robot", default="demo")
    parser.add_argument("--start", type=float, default=100.0)
    parser.add_argument("--speed", type=float, default=2.0)
    parser.add_argument("--period", type=float, default=0.05, help="real seconds between ticks")
    anyio.run(run, parser.parse_args())


if __name__ == "__main__":
    main()
