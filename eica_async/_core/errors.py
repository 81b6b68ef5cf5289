"""The runtime's errors: one root, a few branches.

    EicaError
    ├── ConfigError        a config file is wrong (names the file, the key, what was expected)
    ├── InvalidParameter   a parameter dataclass got a value outside its domain (``require``)
    ├── CodecError         a payload could not be encoded or decoded
    │   ├── MessageTooLarge    over a size limit
    │   └── UnknownMessageType the type id is not registered
    ├── TransportError     the bus failed (foreign errors, e.g. zenoh's, are wrapped here)
    │   └── ClosedError        used after close
    ├── PermissionDenied   a component asked for something its kind may not do
    └── EscalationError    an actor failed more often than its restart policy allows
"""

from __future__ import annotations


class EicaError(Exception):
    """Root of every error the runtime raises on purpose."""


class ConfigError(EicaError):
    def __init__(self, file: str, key: str, expected: str, got: object = None) -> None:
        self.file, self.key, self.expected, self.got = file, key, expected, got
        detail = f", got {got!r}" if got is not None else ""
        super().__init__(f"{file}: {key}: expected {expected}{detail}")


class InvalidParameter(EicaError):
    """A parameter out of its domain, raised by a dataclass's ``__post_init__``;
    ``schema.build`` turns it into a ``ConfigError`` naming the file and the key."""

    def __init__(self, owner: str, name: str, expected: str, got: object) -> None:
        self.owner, self.name, self.expected, self.got = owner, name, expected, got
        super().__init__(f"{owner}.{name}: expected {expected}, got {got!r}")


def require(ok: bool, owner: str, name: str, expected: str, got: object) -> None:
    """Raise ``InvalidParameter`` unless ``ok`` (for parameter dataclasses)."""
    if not ok:
        raise InvalidParameter(owner, name, expected, got)


class CodecError(EicaError):
    """A payload that cannot be turned into a message, or a message that cannot be encoded."""


class MessageTooLarge(CodecError):
    pass


class UnknownMessageType(CodecError):
    pass


class TransportError(EicaError):
    pass


class ClosedError(TransportError):
    pass


class PermissionDenied(EicaError):
    pass


class EscalationError(EicaError):
    def __init__(self, actor: str, restarts: int, within_s: float) -> None:
        self.actor = actor
        super().__init__(f"actor {actor!r} failed {restarts} times within {within_s} s")
