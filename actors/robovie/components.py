"""Robovie II's component kinds, as the ``eica.components`` entry point lists them."""

from __future__ import annotations

from typing import Any

from .executer import RobovieExecuter

COMPONENTS: dict[str, Any] = {
    "robovie.executer": RobovieExecuter,
}
