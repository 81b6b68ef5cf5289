"""A swarm's dataflow graph, from the ports its actor kinds declare, checked at load.

Every actor of a config (and every component an actor says it creates at run time,
``Actor.will_create`` / ``Process.creates``) contributes its input and output topics
(``Actor.ports``). A producer feeds a consumer where their keys overlap. The check says
what would otherwise go wrong silently at run time: an input nobody produces, a producer
whose message type its consumer drops (counted as ``wrong_type``), two producers of one
command channel, a motor plan acting on a channel the integrator does not integrate (its
every action refused), an executer with no integrator to command it.

``eica graph CONFIG`` prints it (``text``, ``dot``, ``mermaid``, ``png``, ``svg``).
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .actor import Actor, Kind
from .errors import ConfigError
from .topics import ACTOR, Category, OptionalInput, Topic, message_types, overlaps

if TYPE_CHECKING:
    from .config import SwarmConfig
    from .registry import ComponentRegistry

FORMATS = ("text", "dot", "mermaid", "png", "svg")


@dataclasses.dataclass(frozen=True, slots=True)
class Port:
    topic: Topic[Any]
    optional: bool = False


@dataclasses.dataclass(frozen=True, slots=True)
class ActorNode:
    """One actor of the graph: what runs, where, how often, what it reads and writes."""

    name: str
    kind: str            # the registered kind ("gaze.human_head")
    eica_kind: Kind      # process, reflex, motor plan, executer, integrator
    group: str
    rate_hz: float
    inputs: tuple[Port, ...]
    #: topics it publishes (``{actor}`` resolved to its name)
    outputs: tuple[Topic[Any], ...]
    #: command channels it acts on (a motor plan) or reacts on (a reflex)
    channels: tuple[str, ...]
    #: the config key it comes from, for errors ("actors[2]", "actors[2].params.components[0]")
    path: str
    created_by: str = ""
    #: created at run time under a name the config does not know (``Process.creates``)
    dynamic: bool = False
    #: the actors it steers by name (``Process.steers``): control edges
    steers: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True, slots=True)
class Edge:
    producer: str
    consumer: str
    topic: Topic[Any]    # the producer's output
    optional: bool = False

    @property
    def priority(self) -> bool:
        """The reflex path: straight to the executer, past the integrator."""
        return self.topic.category in (Category.REFLEX, Category.SAFETY)


@dataclasses.dataclass(frozen=True, slots=True)
class Graph:
    file: str
    robot: str
    nodes: tuple[ActorNode, ...]
    edges: tuple[Edge, ...]
    #: optional inputs nobody produces: (consumer, topic)
    unfed: tuple[tuple[str, Topic[Any]], ...] = ()

    def node(self, name: str) -> ActorNode:
        return next(n for n in self.nodes if n.name == name)

    @property
    def groups(self) -> dict[str, tuple[ActorNode, ...]]:
        out: dict[str, list[ActorNode]] = {}
        for n in self.nodes:
            out.setdefault(n.group, []).append(n)
        return {g: tuple(ns) for g, ns in out.items()}

    def priority_path(self) -> tuple[Edge, ...]:
        return tuple(e for e in self.edges if e.priority)


# --- building and checking -------------------------------------------------------------------
def build_graph(cfg: SwarmConfig, registry: ComponentRegistry,
                params: dict[str, Any] | None = None) -> Graph:
    """The graph of ``cfg``; raises ConfigError (file, key, what was expected) when it does
    not hold together. ``params`` are the actors' built parameters by config path, when the
    caller has them already."""
    from .integrator import ActionIntegrator, IntegratorParams
    from .registry import INTEGRATOR_KIND

    built = dict(params or {})
    nodes: list[ActorNode] = []
    if cfg.integrator is not None:
        integ = cfg.integrator
        nodes.append(_node(ActionIntegrator, INTEGRATOR_KIND, integ.name, integ.group,
                           integ.rate_hz, IntegratorParams(integ.threshold, dict(integ.channels)),
                           "integrator"))
    pending: list[tuple[Any, str, str]] = [(spec, f"actors[{i}]", "")
                                           for i, spec in enumerate(cfg.actors)]
    while pending:
        spec, path, creator = pending.pop(0)
        cls = registry.get(spec.kind)
        if cls is None:
            known = ", ".join(registry.names())
            raise ConfigError(cfg.file, f"{path}.kind", f"a registered kind ({known})", spec.kind)
        p = built.get(path)
        if p is None:
            p = built[path] = registry.params_for(spec.kind, spec.params, cfg.file, path)
        group = spec.group or (_group_of(nodes, creator) if creator else "main")
        nodes.append(_node(cls, spec.kind, spec.name, group, spec.rate_hz or cls.base_rate_hz,
                           p, path, creator))
        pending.extend((c, f"{path}.params.components[{j}]", spec.name)
                       for j, c in enumerate(cls.will_create(p)))
        for kind in getattr(cls, "creates", ()):
            dyn = registry.get(kind)
            if dyn is None:
                raise ConfigError(cfg.file, f"{path}.kind",
                                  f"a kind whose creates names registered kinds ({cls.__name__})",
                                  kind)
            nodes.append(_dynamic(dyn, kind, group, f"{path}.kind", spec.name))
    _check_names(cfg.file, nodes)
    _check_steered(cfg.file, nodes)
    edges, unfed = _connect(cfg.file, nodes)
    _check_channels(cfg.file, nodes)
    return Graph(cfg.file, cfg.swarm.robot, tuple(nodes), tuple(edges), tuple(unfed))


def _group_of(nodes: list[ActorNode], name: str) -> str:
    return next((n.group for n in nodes if n.name == name), "main")


def _node(cls: type[Actor], kind: str, name: str, group: str, rate_hz: float, params: Any,
          path: str, creator: str = "") -> ActorNode:
    inputs, outputs = cls.ports(params)
    ports = tuple(Port(i.topic.for_actor(name), True) if isinstance(i, OptionalInput)
                  else Port(i.for_actor(name)) for i in inputs)
    acting = cls.kind in (Kind.MOTOR_PLAN, Kind.REFLEX)
    channels = tuple(o.name for o in outputs if acting and o.category is Category.COMMAND)
    outs = tuple(o.for_actor(name) for o in outputs
                 if not (acting and o.category is Category.COMMAND))
    return ActorNode(name, kind, cls.kind, group, float(rate_hz), ports, outs, channels, path,
                     creator, steers=_steered(cls, params))


def _steered(cls: type[Actor], params: Any) -> tuple[str, ...]:
    steered = getattr(cls, "steered", None)
    if steered is None:
        return ()
    try:
        return tuple(steered(params))
    except (AttributeError, TypeError):  # a kind created at run time: no parameters yet
        return tuple(getattr(cls, "steers", ()))


def _dynamic(cls: type[Actor], kind: str, group: str, path: str, creator: str) -> ActorNode:
    # Its name and parameters arrive with the create: the kind's ports with no parameters
    # stand for them ({actor} stays a wildcard), which is all a kind whose ports do not
    # depend on its parameters needs.
    node = _node(cls, kind, ACTOR, group, cls.base_rate_hz, None, path, creator)
    return dataclasses.replace(node, name=f"{kind} (created by {creator})", dynamic=True)


def _check_names(file: str, nodes: list[ActorNode]) -> None:
    seen: dict[str, ActorNode] = {}
    for n in nodes:
        if n.dynamic:
            continue
        other = seen.get(n.name)
        if other is not None:
            raise ConfigError(file, f"{n.path}.name", "a name used once in the swarm",
                              f"{n.name} (also {other.path})")
        seen[n.name] = n


def _check_steered(file: str, nodes: list[ActorNode]) -> None:
    # a misspelt plan name would be steered silently: control messages to nobody
    names = {n.name for n in nodes if not n.dynamic}
    for n in nodes:
        for target in n.steers:
            if target not in names:
                raise ConfigError(file, n.path, f"an actor named {target!r} for {n.name} to "
                                  f"steer ({n.kind} steers {', '.join(n.steers)})",
                                  f"none (actors: {', '.join(sorted(names))})")


def _keys(topic: Topic[Any]) -> str:
    # an unresolved {actor} (a component created at run time) is any name
    return topic.path.replace(ACTOR, "*")


def _connect(file: str, nodes: list[ActorNode]) -> tuple[list[Edge], list[tuple[str, Topic[Any]]]]:
    edges: list[Edge] = []
    unfed: list[tuple[str, Topic[Any]]] = []
    for c in nodes:
        for port in c.inputs:
            fed = False
            for p in nodes:
                if p is c:
                    continue
                for out in p.outputs:
                    if not overlaps(_keys(out), _keys(port.topic)):
                        continue
                    _check_types(file, p, out, c, port.topic)
                    edges.append(Edge(p.name, c.name, out, port.optional))
                    fed = True
            if fed:
                continue
            if port.optional:
                unfed.append((c.name, port.topic))
                continue
            raise ConfigError(file, c.path, f"a producer of {port.topic} for {c.name} "
                              "(or the input declared optional)", _no_producer(port.topic))
    return edges, unfed


def _no_producer(topic: Topic[Any]) -> str:
    if topic.category is Category.COMMAND:
        return "no [integrator] in the config to command the executer"
    return "no actor of the config publishes it"


def _check_types(file: str, p: ActorNode, out: Topic[Any], c: ActorNode,
                 wanted: Topic[Any]) -> None:
    accepted = message_types(wanted.msg_type)
    for t in message_types(out.msg_type):
        if not any(issubclass(t, a) for a in accepted):
            names = " | ".join(a.__name__ for a in accepted)
            raise ConfigError(file, c.path, f"{c.name} reads {wanted.path} as {names}",
                              f"{p.name} ({p.path}) publishes {t.__name__} on {out.path}")


def _check_channels(file: str, nodes: list[ActorNode]) -> None:
    producers: dict[str, ActorNode] = {}
    for n in nodes:
        for out in n.outputs:
            if out.category is not Category.COMMAND:
                continue
            other = producers.get(out.name)
            if other is not None and other.name != n.name:
                raise ConfigError(file, n.path, f"one producer of the command channel {out.path}",
                                  f"{n.name} and {other.name} ({other.path})")
            producers[out.name] = n
    integrated = {ch for n in nodes if n.eica_kind is Kind.INTEGRATOR for ch in
                  (o.name for o in n.outputs if o.category is Category.COMMAND)}
    executers = [n for n in nodes if n.eica_kind is Kind.EXECUTER]
    for n in nodes:
        if n.eica_kind is Kind.MOTOR_PLAN:
            for ch in n.channels:
                if ch not in integrated:
                    known = ", ".join(sorted(integrated)) or "none"
                    raise ConfigError(file, n.path, f"a channel of [integrator.channels] "
                                      f"({known}) for {n.name} to act on", ch)
        if n.eica_kind is Kind.REFLEX and n.channels and not executers:
            raise ConfigError(file, n.path, f"an executer for {n.name}'s reflexes", "none")


# --- drawing ---------------------------------------------------------------------------------
def _types(topic: Topic[Any]) -> str:
    return " | ".join(t.__name__ for t in message_types(topic.msg_type))


def _merged(graph: Graph) -> list[tuple[str, str, Topic[Any], bool]]:
    """Edges with one line per (producer, consumer, topic)."""
    seen: dict[tuple[str, str, str], tuple[str, str, Topic[Any], bool]] = {}
    for e in graph.edges:
        k = (e.producer, e.consumer, e.topic.path)
        if k not in seen:
            seen[k] = (e.producer, e.consumer, e.topic, e.optional)
    return list(seen.values())


def to_text(graph: Graph) -> str:
    lines = [f"{graph.file}: robot {graph.robot!r}, {len(graph.nodes)} actors in "
             f"{len(graph.groups)} groups"]
    for group, nodes in graph.groups.items():
        lines.append("")
        lines.append(f"group {group}")
        for n in nodes:
            made = f", created by {n.created_by}" if n.created_by else ""
            lines.append(f"  {n.name}  [{n.kind}, {n.eica_kind.value}, {n.rate_hz:g} Hz{made}]")
            for port in n.inputs:
                src = sorted({e.producer for e in graph.edges
                              if e.consumer == n.name and overlaps(_keys(e.topic),
                                                                     _keys(port.topic))})
                opt = " (optional)" if port.optional else ""
                lines.append(f"    <- {port.topic.path} {_types(port.topic)}{opt}: "
                             f"{', '.join(src) or 'nobody'}")
            for out in n.outputs:
                dst = sorted({e.consumer for e in graph.edges
                              if e.producer == n.name and e.topic == out})
                lines.append(f"    -> {out.path} {_types(out)}: {', '.join(dst) or 'nobody'}")
            for ch in n.channels:
                how = "reacts on" if n.eica_kind is Kind.REFLEX else "acts on"
                lines.append(f"    {how} channel {ch}")
            if n.steers:
                lines.append(f"    steers {', '.join(n.steers)}")
            made_here = [m.name for m in graph.nodes if m.created_by == n.name]
            if made_here:
                lines.append(f"    creates {', '.join(made_here)}")
    prio = graph.priority_path()
    lines.append("")
    if prio:
        lines.append("priority (reflex) path: " + "; ".join(
            f"{e.producer} -> {e.topic.path} -> {e.consumer}" for e in prio))
    else:
        lines.append("priority (reflex) path: none (no reflex in this swarm)")
    return "\n".join(lines) + "\n"


def _id(name: str) -> str:
    return "n_" + "".join(c if c.isalnum() else "_" for c in name)


_SHAPES = {Kind.PROCESS: "box", Kind.REFLEX: "octagon", Kind.MOTOR_PLAN: "box",
           Kind.EXECUTER: "box3d", Kind.INTEGRATOR: "diamond"}
_FILL = {Kind.PROCESS: "#e8f0fe", Kind.REFLEX: "#fde2e1", Kind.MOTOR_PLAN: "#e6f4ea",
         Kind.EXECUTER: "#fef7e0", Kind.INTEGRATOR: "#f3e8fd"}


def _topic_nodes(graph: Graph) -> dict[str, tuple[Topic[Any], list[str], list[tuple[str, bool]]]]:
    """Per produced topic (its path): the topic, its producers, its consumers (optional?)."""
    out: dict[str, tuple[Topic[Any], list[str], list[tuple[str, bool]]]] = {}
    for e in graph.edges:
        _, producers, consumers = out.setdefault(e.topic.path, (e.topic, [], []))
        if e.producer not in producers:
            producers.append(e.producer)
        if (e.consumer, e.optional) not in consumers:
            consumers.append((e.consumer, e.optional))
    # what no actor reads (traces, states for observers: recorders and eica status do)
    for n in graph.nodes:
        for o in n.outputs:
            _, producers, _ = out.setdefault(o.path, (o, [], []))
            if n.name not in producers:
                producers.append(n.name)
    return out


def _colour(topic: Topic[Any]) -> str:
    if topic.category in (Category.REFLEX, Category.SAFETY):
        return "#d93025"   # the priority path
    if topic.category in (Category.ACTION, Category.COMMAND):
        return "#188038"   # actions and commands: the way to the robot
    return "#444444"


def to_dot(graph: Graph) -> str:
    """Actors as boxes in one cluster per group (an OS process under ``eica launch``),
    topics as ellipses between their producers and consumers (as ``rqt_graph`` draws
    them), the priority (reflex) path in red, optional inputs dashed."""
    out = ["digraph eica {", '  rankdir=LR; fontname="Helvetica"; ranksep=0.5; nodesep=0.15;',
           '  node [fontname="Helvetica", fontsize=10, style=filled];',
           '  edge [arrowsize=0.6];',
           f'  label="{Path(graph.file).name}: actors (boxes) in their groups, topics '
           '(ellipses); red: the reflex path, green: actions and commands, dashed: '
           'optional, blue dotted: control (intentionality)"; labelloc=t; fontsize=12;']
    for i, (group, nodes) in enumerate(graph.groups.items()):
        out.append(f"  subgraph cluster_{i} {{")
        out.append(f'    label="group {group}"; style=rounded; color="#888888";')
        for n in nodes:
            made = f"\\n(created by {n.created_by})" if n.created_by else ""
            label = f"{n.name}\\n{n.kind}\\n{n.eica_kind.value}, {n.rate_hz:g} Hz{made}"
            dashed = ', style="filled,dashed"' if n.dynamic else ""
            out.append(f'    {_id(n.name)} [label="{label}", shape={_SHAPES[n.eica_kind]}, '
                       f'fillcolor="{_FILL[n.eica_kind]}"{dashed}];')
        out.append("  }")
    for path, (topic, producers, consumers) in _topic_nodes(graph).items():
        t = _id("t_" + path)
        colour = _colour(topic)
        out.append(f'  {t} [label="{path}\\n{_types(topic)}", shape=ellipse, fontsize=8, '
                   f'fillcolor="white", color="{colour}", fontcolor="{colour}"];')
        width = 2 if colour != "#444444" else 1
        for p in producers:
            out.append(f'  {_id(p)} -> {t} [color="{colour}", penwidth={width}];')
        for c, opt in consumers:
            style = ", style=dashed" if opt else ""
            out.append(f'  {t} -> {_id(c)} [color="{colour}", penwidth={width}{style}];')
    for n in graph.nodes:  # control: attentionality, intentionality, drop, by name
        for target in n.steers:
            out.append(f'  {_id(n.name)} -> {_id(target)} [style=dotted, color="#1a73e8", '
                       'arrowhead=vee, constraint=false];')
    out.append("}")
    return "\n".join(out) + "\n"


def to_mermaid(graph: Graph) -> str:
    """The same drawing as ``to_dot``, for Markdown that renders Mermaid (GitHub, GitLab)."""
    out = ["flowchart LR"]
    for group, nodes in graph.groups.items():
        out.append(f'  subgraph {_id("g_" + group)}["group {group}"]')
        for n in nodes:
            label = f"{n.name}<br/>{n.kind}<br/>{n.eica_kind.value}, {n.rate_hz:g} Hz"
            shape = ("{{", "}}") if n.eica_kind is Kind.INTEGRATOR else ("[", "]")
            out.append(f'    {_id(n.name)}{shape[0]}"{label}"{shape[1]}')
        out.append("  end")
    links: list[str] = []
    red: list[int] = []
    for path, (topic, producers, consumers) in _topic_nodes(graph).items():
        t = _id("t_" + path)
        out.append(f'  {t}(["{path}<br/>{_types(topic)}"])')
        priority = topic.category in (Category.REFLEX, Category.SAFETY)
        for p in producers:
            if priority:
                red.append(len(links))
            links.append(f"  {_id(p)} {'==>' if priority else '-->'} {t}")
        for c, opt in consumers:
            if priority:
                red.append(len(links))
            links.append(f"  {t} {'-.->' if opt else ('==>' if priority else '-->')} {_id(c)}")
    out += links
    out += [f"  {_id(n.name)} -. control .-> {_id(t)}" for n in graph.nodes for t in n.steers]
    if red:
        out.append(f"  linkStyle {','.join(map(str, red))} stroke:#d93025,stroke-width:2px")
    return "\n".join(out) + "\n"


def render(graph: Graph, fmt: str, out: Path | None = None) -> str | bytes:
    """The graph in ``fmt``; ``png`` and ``svg`` through Graphviz's ``dot`` (Debian's
    ``graphviz`` package), which must be installed."""
    if fmt == "text":
        return to_text(graph)
    if fmt == "dot":
        return to_dot(graph)
    if fmt == "mermaid":
        return to_mermaid(graph)
    if fmt in ("png", "svg"):
        return draw(graph, fmt)
    raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")


def draw(graph: Graph, fmt: str = "png") -> bytes:
    """The picture, by Graphviz (``dot -T<fmt>``); GraphvizMissing when it is not installed."""
    dot = shutil.which("dot")
    if dot is None:
        raise GraphvizMissing("drawing a graph needs Graphviz's dot (Debian: apt-get install "
                              "graphviz); --format dot prints its input")
    done = subprocess.run([dot, f"-T{fmt}"], input=to_dot(graph).encode(), capture_output=True,
                          check=False, timeout=120)
    if done.returncode != 0:
        raise GraphvizMissing(f"dot failed: {done.stderr.decode(errors='replace').strip()}")
    return done.stdout


class GraphvizMissing(RuntimeError):
    """Graphviz's ``dot`` is not installed, or failed."""


def config_graph(path: str | Path) -> Graph:
    """The graph of the config at ``path``, with every installed application's kinds."""
    from .config import load_config
    from .registry import ComponentRegistry

    registry = ComponentRegistry.with_plugins()
    cfg = load_config(path, registry)
    return build_graph(cfg, registry)


def write_picture(config: str | Path, out: str | Path, fmt: str = "") -> Path:
    """Draw the graph of ``config`` into ``out`` (``png`` or ``svg``, from its suffix unless
    ``fmt`` says): what a report includes (``eica_async._core.graph.write_picture``)."""
    target = Path(out)
    kind = fmt or target.suffix.lstrip(".") or "png"
    target.write_bytes(draw(config_graph(config), kind))
    return target
