"""For writing a transport or a benchmark: the pieces below the actor's API
(like ``trio.lowlevel``). An actor or a config never needs these."""

from ._core.config import merge
from ._core.node import raise_if_refused
from ._core.paths import resolve
from ._core.runner import precise_loop
from ._core.scheduler import StepFn
from ._core.supervision import Handle
from ._core.topics import intersects, qos_of
from ._core.transport import Handler, PresenceHandler, Subscription

__all__ = [
    "Handle",
    "Handler",
    "PresenceHandler",
    "StepFn",
    "Subscription",
    "intersects",
    "merge",
    "precise_loop",
    "qos_of",
    "raise_if_refused",
    "resolve",
]
