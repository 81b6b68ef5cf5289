#!/usr/bin/env python3
"""Micro figures of the message path: building a message, encoding it and decoding it (us
per call, the best of ``--repeat`` timings of ``--number`` calls), for three messages of
the hot paths. Prints one JSON object. Run it in another tree's checkout to compare:

    .venv/bin/python scripts/message_costs.py
    PYTHONPATH=/path/to/other/tree .venv/bin/python scripts/message_costs.py
"""

from __future__ import annotations

import argparse
import functools
import json
import timeit
from collections.abc import Callable
from typing import Any

import numpy as np

from actors.gaze.messages import MarkerFrame
from eica_async import Action, Codec, Message, MessageRegistry
from transports.zenoh.peer import PeerPing

POSITIONS = np.zeros((28, 3), np.float32)
VALID = np.ones(28, bool)
CASES: dict[str, Callable[[], Message]] = {
    "PeerPing": lambda: PeerPing(2000, 1.5, 1.5, b"x" * 24),
    "Action": lambda: Action("head", {"yaw": 0.5, "pitch": 0.1}, "plan", 0.7, 1.0, 0.2),
    "MarkerFrame": lambda: MarkerFrame(1.0, POSITIONS, VALID),
}


def figures(number: int, repeat: int) -> dict[str, Any]:
    codec = Codec(MessageRegistry.with_plugins())
    out: dict[str, Any] = {}
    for name, make in CASES.items():
        msg = make()
        data = codec.encode(msg)
        codec.decode(data)  # the decoder is built on first use
        row: dict[str, float] = {"bytes": len(data)}
        calls: dict[str, Callable[[], object]] = {
            "construct_us": make, "encode_us": functools.partial(codec.encode, msg),
            "decode_us": functools.partial(codec.decode, data)}
        for what, fn in calls.items():
            row[what] = round(min(timeit.repeat(fn, number=number, repeat=repeat))
                              / number * 1e6, 2)
        out[name] = row
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    print(json.dumps(figures(args.number, args.repeat)))


if __name__ == "__main__":
    main()
