"""A swarm's configuration: validated value objects loaded from ``configs/*.toml``.

Errors name the file, the key path and what was expected; actor parameters are
checked against the ``Params`` dataclass of the actor's registered kind.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from .errors import ConfigError, EicaError, require
from .schema import build

if TYPE_CHECKING:  # the registry's replay kind reads configs: no import circle
    from .registry import ComponentRegistry
    from .transport import Transport


Mode = Literal["select", "blend"]


# The integrator's per-channel spec lives here, not with the integrator: loading a
# config (the launcher, the router) must not import the actor machinery.
@dataclasses.dataclass(frozen=True, slots=True)
class ChannelSpec:
    mode: Mode = "select"
    #: command keys that are angles in radians, averaged on the circle when blending
    angles: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True, slots=True)
class ActorSpec:
    #: the component kind (`eica params` lists them), e.g. "gaze.human_head"
    kind: str
    #: the actor's name: its topics and status rows carry it
    name: str
    #: the OS process (``eica launch``) it runs in
    group: str = "main"
    #: EICA's attentionality: scales the polling rate (0 sleeps until woken)
    attentionality: float = 1.0
    #: EICA's intentionality: the weight of a motor plan's commands at the integrator
    intentionality: float = 0.0
    #: ticks per second at attentionality 1 (default: the kind's own)
    rate_hz: float | None = None
    params: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        # InvalidParameter names the field: schema.build reports "actors[3].rate_hz: ..."
        require(bool(self.name) and "/" not in self.name and "*" not in self.name, "actor",
                "name", "a non-empty name without '/' or '*'", self.name)
        require(self.attentionality >= 0, "actor", "attentionality", "a number >= 0",
                self.attentionality)
        require(self.rate_hz is None or self.rate_hz > 0, "actor", "rate_hz",
                "a rate > 0 (ticks per second)", self.rate_hz)


@dataclasses.dataclass(frozen=True, slots=True)
class IntegratorSpec:
    #: the action integrator's actor name (the executers take commands from it)
    name: str = "integrator"
    #: the OS process it runs in
    group: str = "main"
    #: integration cycles per second
    rate_hz: float = 100.0
    #: level 1: plans whose intentionality is under this are muted
    threshold: float = 0.05
    #: how each command channel combines its plans (select or blend)
    channels: dict[str, ChannelSpec] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        # a rate of 0 (or less) divided by zero deep in the scheduler, in a traceback
        require(self.rate_hz > 0, "integrator", "rate_hz", "a rate > 0 (cycles per second)",
                self.rate_hz)
        require(0.0 <= self.threshold <= 1.0, "integrator", "threshold",
                "an intentionality in [0, 1]", self.threshold)


@dataclasses.dataclass(frozen=True, slots=True)
class ClockSpec:
    #: "real": the wall clock; "virtual": discrete-event time, as fast as the CPU
    mode: Literal["real", "virtual"] = "real"


@dataclasses.dataclass(frozen=True, slots=True)
class SchedulingSpec:
    #: the shortest polling period any attentionality gives
    min_period_s: float = 0.0005
    #: the longest (an attentionality near 0 polls this rarely)
    max_period_s: float = 60.0
    #: how often each node publishes its actors' status (``eica status``)
    status_period_s: float = 1.0
    #: s: real time only: timer wake-ups are rounded up onto a grid of this many seconds
    #: from the clock's origin, so the ticks due in one slot share one wake-up; a tick may
    #: run up to this much late (0: exact deadlines); wakes by a message are never delayed
    #: [choice: the servo line's 5 ms cycle, the soonest a command moves a servo; decision
    #: 0217]
    timer_slack_s: float = 0.005

    def __post_init__(self) -> None:
        # a slack is latency every tick may pay: beyond 0.1 s it is a slower rate, not slack
        require(math.isfinite(self.timer_slack_s) and 0.0 <= self.timer_slack_s <= 0.1,
                "scheduling", "timer_slack_s", "seconds in [0, 0.1]", self.timer_slack_s)


@dataclasses.dataclass(frozen=True, slots=True)
class SupervisionSpec:
    #: restarts of a failing actor allowed within ``within_s`` before the node escalates
    max_restarts: int = 3
    #: the window those restarts are counted over
    within_s: float = 10.0


@dataclasses.dataclass(frozen=True, slots=True)
class TransportSpec:
    """``[transport]``: ``kind`` names an installed transport (an ``eica.transports`` entry
    point); a ``[transport.KIND]`` table holds each transport's own settings, checked by
    that transport at load (decision 0144)."""

    #: the transport: an installed ``eica.transports`` entry point; left out: the one
    #: installed as the default (the in-process transport)
    kind: str | None = None
    #: KIND -> that transport's checked settings, one per ``[transport.KIND]`` table
    settings: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def resolved_kind(self) -> str:
        from .transport import default_kind

        return self.kind if self.kind is not None else default_kind()

    @property
    def cls(self) -> type[Transport]:
        """The transport's class (imports it)."""
        from .transport import transport_class

        return transport_class(self.resolved_kind)

    @property
    def chosen(self) -> Any:
        """The settings of the chosen kind (its defaults when the config has no table)."""
        kind = self.resolved_kind
        if kind in self.settings:
            return self.settings[kind]
        return self.cls.settings_from_table({}, "<defaults>", f"transport.{kind}")


def transport_spec(data: Any, file: str) -> TransportSpec:
    """``[transport]`` checked: a known kind, and every ``[transport.KIND]`` table checked by
    its own transport (so a third party's table is as strict as ours)."""
    from .transport import kinds

    if not isinstance(data, dict):
        raise ConfigError(file, "transport", "a table", type(data).__name__)
    known = kinds()
    kind = data.get("kind")
    if kind is not None and kind not in known:
        raise ConfigError(file, "transport.kind",
                          f"an installed transport, one of {', '.join(known)}", kind)
    if kind is not None:
        _importable(kind, file, "transport.kind")
    settings: dict[str, Any] = {}
    for key, table in data.items():
        if key == "kind":
            continue
        if key not in known:
            raise ConfigError(file, f"transport.{key}",
                              "kind, or a settings table named after an installed transport "
                              f"([transport.KIND], KIND one of {', '.join(known)})",
                              "unknown key")
        if not isinstance(table, dict):
            raise ConfigError(file, f"transport.{key}", "a table", table)
        cls = _importable(key, file, f"transport.{key}")
        settings[key] = cls.settings_from_table(table, file, f"transport.{key}")
    return TransportSpec(kind=kind, settings=settings)


def _importable(kind: str, file: str, key: str) -> type[Transport]:
    from .transport import transport_class

    try:
        return transport_class(kind)
    except EicaError as exc:  # installed but not importable (its library missing)
        raise ConfigError(file, key, "a transport that can be imported", str(exc)) from exc


@dataclasses.dataclass(frozen=True, slots=True)
class SwarmSpec:
    #: the robot's name: every key is eica/<robot>/...
    robot: str = "robot"
    #: the swarm's name (status, recordings)
    name: str = "swarm"
    #: seeds every actor's random generator
    seed: int = 0
    #: groups that only components created at runtime live in (``eica launch`` starts them too)
    groups: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True, slots=True)
class SwarmConfig:
    swarm: SwarmSpec = SwarmSpec()
    clock: ClockSpec = ClockSpec()
    transport: TransportSpec = TransportSpec()
    scheduling: SchedulingSpec = SchedulingSpec()
    supervision: SupervisionSpec = SupervisionSpec()
    integrator: IntegratorSpec | None = None
    actors: tuple[ActorSpec, ...] = ()
    #: application sections (e.g. [robovie], [gaze]) the runtime passes through unread
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)
    file: str = "<memory>"

    @property
    def groups(self) -> tuple[str, ...]:
        names = [a.group for a in self.actors] + list(self.swarm.groups)
        if self.integrator is not None:
            names.append(self.integrator.group)
        return tuple(dict.fromkeys(names))

    def actors_in(self, group: str | None) -> tuple[ActorSpec, ...]:
        return tuple(a for a in self.actors if group is None or a.group == group)

    def replace(self, **changes: Any) -> SwarmConfig:
        return dataclasses.replace(self, **changes)


_CORE_SECTIONS = {"swarm", "clock", "transport", "scheduling", "supervision", "integrator",
                  "actors"}


def load_config(path: str | Path, registry: ComponentRegistry | None = None) -> SwarmConfig:
    file = str(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(file, "<file>", "an existing file", "not found") from None
    except OSError as exc:  # a directory, no permission...
        raise ConfigError(file, "<file>", "a readable TOML file", exc.strerror) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(file, "<file>", "valid TOML", str(exc)) from None
    return config_from_mapping(_extended(Path(path), data, ()), file, registry)


def _extended(path: Path, data: dict[str, Any], seen: tuple[Path, ...]) -> dict[str, Any]:
    """``data``, read from ``path``, on top of its ``extends`` chain (relative to ``path``)."""
    base = data.pop("extends", None)
    if base is None:
        return data
    file = str(path)
    if not isinstance(base, str):
        raise ConfigError(file, "extends", "the path of a base config", base)
    parent = path.parent / base
    chain = (*seen, path.resolve())
    if parent.resolve() in chain:
        raise ConfigError(file, "extends", "a base that does not extend this file again",
                          " -> ".join(p.name for p in (*chain, parent)))
    try:
        with open(parent, "rb") as fh:
            parent_data = tomllib.load(fh)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(file, "extends", "a readable TOML file", f"{parent}: {exc}") from None
    return merge(_extended(parent, parent_data, chain), data)


def merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` on top of ``base``: tables merge key by key, anything else (arrays too) replaces."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def config_from_mapping(data: dict[str, Any], file: str = "<memory>",
                        registry: ComponentRegistry | None = None) -> SwarmConfig:
    core = {k: v for k, v in data.items() if k in _CORE_SECTIONS and k != "transport"}
    extra = {k: v for k, v in data.items() if k not in _CORE_SECTIONS}
    cfg = build(SwarmConfig, core, file, "")
    transport = transport_spec(data.get("transport", {}), file)
    cfg = dataclasses.replace(cfg, transport=transport, extra=extra, file=file)
    _check_names(cfg)
    if registry is not None:
        from .graph import build_graph  # the graph reads the config's types

        built = {f"actors[{i}]": registry.params_for(spec.kind, spec.params, file,
                                                     f"actors[{i}]")
                 for i, spec in enumerate(cfg.actors)}
        # every input fed, types agreeing, one producer per command channel: before it runs
        build_graph(cfg, registry, built)
    return cfg


def _check_names(cfg: SwarmConfig) -> None:
    seen: set[str] = set()
    names = [a.name for a in cfg.actors] + ([cfg.integrator.name] if cfg.integrator else [])
    for i, name in enumerate(names):
        if name in seen:
            raise ConfigError(cfg.file, f"actors[{i}].name", "a name used once", name)
        seen.add(name)
