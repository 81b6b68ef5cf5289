"""Component kinds by name: what ``CreateComponent`` and configs may instantiate.

Built by the entry point that starts a node (core kinds plus the application's,
listed under the ``eica.components`` entry point) and passed to the node; no
class path that arrives in a message or a config is ever imported.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from . import plugins
from .actor import Actor
from .errors import ConfigError
from .integrator import ActionIntegrator
from .schema import build

INTEGRATOR_KIND = "eica.integrator"


class ComponentRegistry:
    def __init__(self, kinds: Mapping[str, type[Actor]] | None = None) -> None:
        from ..record._replay import REPLAY_KIND, ReplaySource  # replay builds on the registry

        self._kinds: dict[str, type[Actor]] = {INTEGRATOR_KIND: ActionIntegrator,
                                               REPLAY_KIND: ReplaySource}
        #: ``eica.components`` entry points not loaded yet (see ``with_plugins``)
        self._unloaded: dict[str, Any] = {}
        for name, cls in (kinds or {}).items():
            self.add(name, cls)

    def add(self, name: str, cls: type[Actor]) -> None:
        if not (isinstance(cls, type) and issubclass(cls, Actor)):
            raise TypeError(f"{name}: {cls!r} is not an Actor class")
        if self._kinds.get(name, cls) is not cls:
            raise ValueError(f"component kind {name!r} is registered twice")
        self._kinds[name] = cls

    def get(self, name: str) -> type[Actor] | None:
        cls = self._kinds.get(name)
        if cls is None and self._unloaded:
            # The entry point named like the kind's prefix first ("example.sweep" ->
            # "example"), then all the others: a node loads only the applications it runs.
            self._load(self._unloaded.get(name.partition(".")[0]))
            cls = self._kinds.get(name)
            if cls is None:
                self._load_all()
                cls = self._kinds.get(name)
        return cls

    def names(self) -> list[str]:
        self._load_all()
        return sorted(self._kinds)

    def _load(self, ep: Any) -> None:
        if ep is None or self._unloaded.pop(ep.name, None) is None:
            return
        for name, kind in ep.load().items():
            self.add(name, kind)

    def _load_all(self) -> None:
        for ep in list(self._unloaded.values()):
            self._load(ep)

    def params_for(self, kind: str, params: Mapping[str, Any], file: str, path: str) -> Any:
        cls = self.get(kind)
        if cls is None:
            known = ", ".join(self.names())
            raise ConfigError(file, f"{path}.kind", f"a registered kind ({known})", kind)
        built = build(cls.Params, params, file, f"{path}.params")
        cls.check_params(built, self, file, f"{path}.params")
        return built

    @classmethod
    def with_plugins(cls) -> ComponentRegistry:
        """Core kinds plus those of every ``eica.components`` entry point, each loaded when a
        kind is first looked up (importing an application can take a second)."""
        registry = cls()
        registry._unloaded = {ep.name: ep for ep in plugins.of("eica.components")}
        return registry
