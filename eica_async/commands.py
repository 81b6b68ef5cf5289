"""For command plugins (the ``eica.commands`` entry point): what a sub-command of
``eica`` needs to parse its arguments, log, and run like the built-in commands."""

from ._cli.argtypes import non_negative, non_negative_int, positive
from ._cli.cli import build_parser
from ._core.graph import GraphvizMissing, write_picture
from ._core.logs import configure_logging
from ._core.runner import cancel_on_signals, die_with_parent, exit_with

__all__ = [
    "GraphvizMissing",
    "build_parser",
    "cancel_on_signals",
    "configure_logging",
    "die_with_parent",
    "exit_with",
    "non_negative",
    "non_negative_int",
    "positive",
    "write_picture",
]
