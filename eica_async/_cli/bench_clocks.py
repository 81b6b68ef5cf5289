"""The virtual-time candidates of issue 2, measured side by side on the same load.

Twenty actors with trivial steps at mixed rates (10–460 Hz) for the same span of
virtual time, under (a) this runtime's heap driver, (b) trio's
``MockClock(autojump_threshold=0)``, one trio task per actor, and (c) an asyncio
loop with virtual time (the ``looptime`` package), one task per actor. (b) and (c)
are optional: installed with the ``bench`` extra; absent, their figure is ``None``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

RATES = [10 + i * (450 / 19) for i in range(20)]


def _count_steps(sleep_until: Callable[[float], Any], now: Callable[[], float],
                 seconds: float, counter: list[int]) -> Callable[[float], Any]:
    async def actor(rate: float) -> None:
        period, deadline = 1.0 / rate, now()
        while deadline < seconds:
            deadline += period
            await sleep_until(deadline)
            counter[0] += 1

    return actor


def trio_mockclock(seconds: float) -> float | None:
    try:
        import trio
        import trio.testing
    except ImportError:
        return None
    counter = [0]

    async def main() -> None:
        actor = _count_steps(trio.sleep_until, trio.current_time, seconds, counter)
        async with trio.open_nursery() as n:
            for r in RATES:
                n.start_soon(actor, r)

    t0 = time.perf_counter()
    trio.run(main, clock=trio.testing.MockClock(autojump_threshold=0))
    return counter[0] / (time.perf_counter() - t0)


def asyncio_looptime(seconds: float) -> float | None:
    try:
        import asyncio

        import looptime
    except ImportError:
        return None
    counter = [0]
    loop = looptime.new_event_loop(start=0.0)

    async def sleep_until(t: float) -> None:
        await asyncio.sleep(max(0.0, t - loop.time()))

    async def main() -> None:
        actor = _count_steps(sleep_until, loop.time, seconds, counter)
        await asyncio.gather(*(actor(r) for r in RATES))

    t0 = time.perf_counter()
    try:
        loop.run_until_complete(main())
    finally:
        loop.close()
    return counter[0] / (time.perf_counter() - t0)


def candidates(seconds: float = 30.0) -> dict[str, float | None]:
    return {"virtual_steps_per_s_trio_mockclock": trio_mockclock(seconds),
            "virtual_steps_per_s_asyncio_looptime": asyncio_looptime(seconds)}
