"""The scenario package's errors: every one an `EicaError`, each naming what it is about.

    EicaError
    ├── ConfigError            (eica_async) a configuration or mapping file is wrong
    │   └── MappingError       a marker-mapping file is wrong (also a ScenarioError)
    └── ScenarioError          a scenario value is inconsistent (shapes, names, times)
        ├── MappingError
        └── ScenarioFileError  a scenario or recording file cannot be read (names the file)
"""

from __future__ import annotations

from eica_async import ConfigError, EicaError


class ScenarioError(EicaError):
    """A scenario value that does not hold together (wrong shapes, unknown markers)."""


class ScenarioFileError(ScenarioError):
    """A file that cannot be read as a scenario or a recording: says which file and what."""

    def __init__(self, file: str, problem: str) -> None:
        self.file, self.problem = file, problem
        super().__init__(f"{file}: {problem}")


class MappingError(ConfigError, ScenarioError):
    """A mapping file's key is wrong or unknown: names the file, the key and what was expected
    (a ConfigError, so callers catching config mistakes catch it too)."""
