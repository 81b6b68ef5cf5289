"""The real-time driver's wait on anyio's primitives (the path a non-asyncio backend takes):
a poke ends it at once and says so; the timeout ends it and says it was not poked."""

from __future__ import annotations

import types

import anyio
import anyio.lowlevel

from eica_async._core.scheduler import _wait_anyio
from eica_async.lowlevel import Handle


def _handle() -> types.SimpleNamespace:
    return types.SimpleNamespace(poked=False, changed=anyio.Event(), waiter=None)


def test_a_poke_ends_the_wait() -> None:
    async def main() -> bool:
        h = _handle()
        async with anyio.create_task_group() as tg:
            tg.start_soon(_poke_soon, h)
            poked = await _wait_anyio(h, None)  # type: ignore[arg-type]
        return poked

    async def _poke_soon(h: types.SimpleNamespace) -> None:
        await anyio.lowlevel.checkpoint()
        Handle.poke(h)  # type: ignore[arg-type]

    assert anyio.run(main) is True


def test_a_poke_before_the_wait_is_not_lost() -> None:
    async def main() -> bool:
        h = _handle()
        Handle.poke(h)  # type: ignore[arg-type]
        return await _wait_anyio(h, 60.0)  # type: ignore[arg-type]

    assert anyio.run(main) is True


def test_the_timeout_ends_the_wait_unpoked() -> None:
    async def main() -> bool:
        return await _wait_anyio(_handle(), 0.01)  # type: ignore[arg-type]

    assert anyio.run(main) is False
