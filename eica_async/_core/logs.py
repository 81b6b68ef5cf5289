"""Logging: structlog, imported when the first line is logged, not before.

Entry points call ``configure_logging``; everything else logs through ``get_logger``.
JSON lines when standard error is not a terminal, readable lines when it is.

structlog and what it imports (logging, pickle, uuid, its processors) cost a launcher
and every node ~0.1 s of a loaded machine before their first message (decision 0165),
and a node at the default level ``warning`` usually logs nothing at all. So
``get_logger`` returns a ``Logger`` that drops a line below the configured level
itself and imports and configures structlog only for the first line it keeps; the
lines that are written are structlog's, exactly as before.
"""

from __future__ import annotations

import sys
import threading
from typing import Any, TextIO

_LEVELS = {"debug": 10, "info": 20, "warning": 30, "warn": 30, "error": 40, "err": 40,
           "exception": 40, "critical": 50, "fatal": 50}
#: lines below this level are dropped without structlog; 0 until an entry point configures
#: logging (a library's user gets structlog's own defaults: every line)
_threshold = 0
#: ``configure_logging``'s level, format and stream, applied when structlog is imported
_pending: tuple[int, bool, TextIO] | None = None
_loading = threading.Lock()


def configure_logging(level: str = "info", json: bool | None = None) -> None:
    """This process's logging: lines at ``level`` and above on standard error, as JSON
    (``json``; by default when standard error is not a terminal)."""
    global _threshold, _pending
    _threshold = _level_number(level)
    # Decided now, as if structlog were configured now: the stream of this moment.
    _pending = (_threshold, not sys.stderr.isatty() if json is None else json, sys.stderr)
    if "structlog" in sys.modules:
        _apply(*_pending)
        _pending = None


def get_logger(name: str) -> Logger:
    """A structlog logger named ``name`` that costs nothing until it writes a line."""
    return Logger(name)


class Logger:
    """What ``structlog.get_logger(name)`` returns, made on the first line kept.

    The level methods and ``bind`` are its own; anything else is the real logger's."""

    __slots__ = ("_context", "_name", "_real")

    def __init__(self, name: str, context: dict[str, Any] | None = None) -> None:
        self._name = name
        self._context = context or {}
        self._real: Any = None

    def bind(self, **values: Any) -> Logger:
        return Logger(self._name, {**self._context, **values})

    def debug(self, event: str | None = None, *args: Any, **kw: Any) -> Any:
        return None if _threshold > 10 else self.real().debug(event, *args, **kw)

    def info(self, event: str | None = None, *args: Any, **kw: Any) -> Any:
        return None if _threshold > 20 else self.real().info(event, *args, **kw)

    def warning(self, event: str | None = None, *args: Any, **kw: Any) -> Any:
        return None if _threshold > 30 else self.real().warning(event, *args, **kw)

    warn = warning

    def error(self, event: str | None = None, *args: Any, **kw: Any) -> Any:
        return None if _threshold > 40 else self.real().error(event, *args, **kw)

    def exception(self, event: str | None = None, *args: Any, **kw: Any) -> Any:
        return None if _threshold > 40 else self.real().exception(event, *args, **kw)

    def critical(self, event: str | None = None, *args: Any, **kw: Any) -> Any:
        return None if _threshold > 50 else self.real().critical(event, *args, **kw)

    def real(self) -> Any:
        """The structlog logger itself (imports structlog)."""
        real = self._real
        if real is None:
            real = _structlog().get_logger(self._name)
            if self._context:
                real = real.bind(**self._context)
            self._real = real
        return real

    def __getattr__(self, name: str) -> Any:  # msg, log, new, unbind...: structlog's
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.real(), name)


def warm() -> None:
    """Import and configure structlog now, so that the first line kept costs nothing: a
    node calls it in a thread while its session opens (the loop only waits then), not
    on its loop at its first warning (~0.05-0.15 s of a loaded machine)."""
    _structlog()


def _structlog() -> Any:
    global _pending
    if "structlog" in sys.modules and _pending is None:
        import structlog

        return structlog
    with _loading:  # warm's thread and a first line on the loop, at once
        if "structlog" not in sys.modules and "rich" not in sys.modules:
            # structlog imports rich (for tracebacks on a terminal) when it is installed:
            # a quarter of a second of CPU. Hidden while structlog loads (it formats
            # tracebacks plainly then); rich stays importable.
            sys.modules["rich"] = None  # type: ignore[assignment]
            try:
                import structlog
            finally:
                sys.modules.pop("rich", None)
        import structlog

        if _pending is not None:
            pending, _pending = _pending, None
            _apply(*pending)
    return structlog


def _level_number(level: str) -> int:
    number = _LEVELS.get(level.lower())
    if number is None:
        import logging

        found = logging.getLevelName(level.upper())
        if not isinstance(found, int):
            raise ValueError(f"unknown log level {level!r}; expected one of "
                             "debug, info, warning, error, critical")
        number = found
    return number


def _apply(level: int, as_json: bool, stream: TextIO) -> None:
    import structlog

    renderer: structlog.typing.Processor = (
        structlog.processors.JSONRenderer() if as_json else structlog.dev.ConsoleRenderer())
    structlog.configure(
        processors=[
            structlog.contextvars.merge_contextvars,
            structlog.processors.add_log_level,
            structlog.processors.TimeStamper(fmt="iso", utc=True),
            structlog.processors.format_exc_info,
            renderer,
        ],
        wrapper_class=structlog.make_filtering_bound_logger(level),
        logger_factory=structlog.PrintLoggerFactory(file=stream),
        cache_logger_on_first_use=True,
    )
