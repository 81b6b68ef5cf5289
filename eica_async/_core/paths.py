"""Paths written in config files.

A relative path in a config is read from the folder of the file that holds it, as
``extends`` is, never from wherever the command happens to run: ``eica record
~/lab/configs/gaze.toml`` works from any directory. A config that extends another
may name its base's files the base's way, so the lookup goes through the folders of
the whole ``extends`` chain, the file's own first, and then the built-in ``configs/``
(so a copy of ``configs/gaze.toml`` edited elsewhere still finds ``robovie2.toml``). A
config made in memory (no file) reads relative paths from the working directory first.
"""

from __future__ import annotations

import functools
import re
import tomllib
from pathlib import Path
from typing import NewType

from .errors import ConfigError

BUILTIN = Path(__file__).resolve().parents[2] / "configs"

ConfigPath = NewType("ConfigPath", str)
"""A field type for ``schema.build``: an existing file named in a config, resolved
(absolute, ``~`` expanded) against the config's folders."""

FileOrName = NewType("FileOrName", str)
"""A field type for ``schema.build``: a name with a scheme (``builtin:1``, ``seed:7``),
kept as it is, or else a ``ConfigPath``."""

_SCHEME = re.compile(r"[A-Za-z][A-Za-z0-9+.-]*:")


def resolve_file_or_name(value: str, file: str, key: str) -> FileOrName:
    return FileOrName(value if _SCHEME.match(value) else resolve(value, file, key))


def resolve(value: str, file: str, key: str) -> ConfigPath:
    """``value`` as an absolute path to an existing file, or a ConfigError naming
    ``file``, ``key`` and the folders it was looked for in."""
    path = Path(value).expanduser()
    dirs = (Path(),) if path.is_absolute() else config_dirs(file)
    for folder in dirs:
        candidate = folder / path
        if candidate.is_file():
            return ConfigPath(str(candidate.resolve()))
    where = "" if path.is_absolute() else \
        f" (a relative path is read from {', '.join(str(d) for d in dirs)})"
    raise ConfigError(file, key, f"the path of an existing file{where}", value)


def config_dirs(file: str) -> tuple[Path, ...]:
    """The folders of ``file`` and of its ``extends`` chain, the file's own first, then
    the built-in configs."""
    path = Path(file)
    if not path.is_file():
        return tuple(dict.fromkeys((Path.cwd(), BUILTIN)))
    return _chain(str(path.resolve()), path.stat().st_mtime_ns)


@functools.lru_cache(maxsize=64)
def _chain(file: str, mtime_ns: int) -> tuple[Path, ...]:  # mtime: a changed file is reread
    seen: list[Path] = []
    path: Path | None = Path(file)
    while path is not None and path.is_file() and path not in seen:  # a cycle ends it
        seen.append(path)
        path = _base(path)
    return tuple(dict.fromkeys([*(p.parent for p in seen), BUILTIN]))


def _base(path: Path) -> Path | None:
    try:
        with open(path, "rb") as fh:
            base = tomllib.load(fh).get("extends")
    except (OSError, tomllib.TOMLDecodeError):  # load_config reports these
        return None
    return (path.parent / base).resolve() if isinstance(base, str) else None
