"""Declared ports and the graph checked at load: every input fed, types agreeing, one
producer per command channel, the integrator commanding the executer; ``eica graph``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any, ClassVar

import pytest

from eica_async import (
    ActorSpec,
    Category,
    ClockTick,
    ComponentRegistry,
    ConfigError,
    Executer,
    MotorPlan,
    PermissionDenied,
    Process,
    Sample,
    Topic,
    channel,
    config_from_mapping,
    optional,
)
from eica_async._core.graph import build_graph, config_graph, render, to_text

from .helpers import ProbeParams, config, make, run_for

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = sorted((ROOT / "configs").glob("*.toml"))

LEVEL = Topic(Category.SENSOR, "level", Sample)
LEVEL_AS_TICK = Topic(Category.SENSOR, "level", ClockTick)
HEAD = channel("head")
ARM = channel("arm")


class Source(Process):
    output_ports = (LEVEL,)


class Reader(Process):
    input_ports = (LEVEL,)


class TickReader(Process):
    input_ports = (LEVEL_AS_TICK,)


class MaybeReader(Process):
    input_ports = (optional(LEVEL),)


class HeadPlan(MotorPlan):
    output_ports = (HEAD,)


class ArmPlan(MotorPlan):
    output_ports = (ARM,)


class Commander(Process):
    """Claims the head's command channel itself, as only the integrator should."""

    output_ports = (HEAD,)


class Robot(Executer):
    pass


KINDS: dict[str, Any] = {"g.source": Source, "g.reader": Reader, "g.tick_reader": TickReader,
                         "g.maybe": MaybeReader, "g.head_plan": HeadPlan, "g.arm_plan": ArmPlan,
                         "g.commander": Commander, "g.robot": Robot}


def _load(*actors: dict[str, Any], integrator: bool = True) -> Any:
    data: dict[str, Any] = {"swarm": {"robot": "t"}, "actors": list(actors)}
    if integrator:
        data["integrator"] = {"name": "blender", "channels": {"head": {"mode": "select"}}}
    return config_from_mapping(data, "swarm.toml", ComponentRegistry(KINDS))


def test_a_well_formed_swarm_loads_and_its_graph_says_who_feeds_whom() -> None:
    cfg = _load({"kind": "g.source", "name": "src"}, {"kind": "g.reader", "name": "rd"},
                {"kind": "g.maybe", "name": "maybe"}, {"kind": "g.head_plan", "name": "plan"},
                {"kind": "g.robot", "name": "robot"})
    graph = build_graph(cfg, ComponentRegistry(KINDS))
    pairs = {(e.producer, e.consumer, e.topic.path) for e in graph.edges}
    assert pairs == {("src", "rd", "sensor/level"), ("src", "maybe", "sensor/level"),
                     ("plan", "blender", "action/plan"), ("blender", "robot", "command/head")}
    assert graph.node("plan").channels == ("head",)


def test_an_input_nobody_produces_is_a_config_error_naming_the_actor() -> None:
    with pytest.raises(ConfigError) as info:
        _load({"kind": "g.reader", "name": "rd"})
    assert str(info.value).startswith(
        "swarm.toml: actors[0]: expected a producer of sensor/level (Sample) for rd (or the "
        "input declared optional)")


def test_an_optional_input_may_go_unfed() -> None:
    cfg = _load({"kind": "g.maybe", "name": "maybe"})
    graph = build_graph(cfg, ComponentRegistry(KINDS))
    # the integrator too: plans may all be created at run time
    assert [(c, t.path) for c, t in graph.unfed] == [("blender", "action/**"),
                                                     ("maybe", "sensor/level")]


def test_disagreeing_message_types_are_a_config_error() -> None:
    with pytest.raises(ConfigError) as info:
        _load({"kind": "g.source", "name": "src"}, {"kind": "g.tick_reader", "name": "rd"})
    msg = str(info.value)
    assert "actors[1]: expected rd reads sensor/level as ClockTick" in msg
    assert "src (actors[0]) publishes Sample on sensor/level" in msg


def test_two_producers_of_one_command_channel_are_a_config_error() -> None:
    with pytest.raises(ConfigError) as info:
        _load({"kind": "g.commander", "name": "rogue"}, {"kind": "g.robot", "name": "robot"})
    assert "expected one producer of the command channel command/head" in str(info.value)
    assert "rogue and blender" in str(info.value)


def test_a_plan_acting_on_a_channel_the_integrator_lacks_is_a_config_error() -> None:
    with pytest.raises(ConfigError) as info:
        _load({"kind": "g.arm_plan", "name": "reach"}, {"kind": "g.robot", "name": "robot"})
    assert ("swarm.toml: actors[0]: expected a channel of [integrator.channels] (head) for "
            "reach to act on, got 'arm'") in str(info.value)


def test_an_executer_without_an_integrator_is_a_config_error() -> None:
    with pytest.raises(ConfigError) as info:
        _load({"kind": "g.robot", "name": "robot"}, integrator=False)
    assert "no [integrator] in the config to command the executer" in str(info.value)


@pytest.mark.parametrize("path", CONFIGS, ids=[p.name for p in CONFIGS])
def test_every_shipped_config_has_a_sound_graph(path: Path) -> None:
    # configs without actors (scenario, model, evaluation files) have an empty one
    graph = config_graph(path)
    names = [n.name for n in graph.nodes]
    assert len(names) == len(set(names))


def test_the_gaze_graph_holds_every_component_setup_creates() -> None:
    graph = config_graph(ROOT / "configs" / "gaze.toml")
    created = {n.name for n in graph.nodes if n.created_by == "setup"}
    assert created == {"human_head", "robot_head", "gaze_map", "speaking", "confirming",
                       "look_at_human", "be_polite", "mutual_attention", "lookAround",
                       "followFace", "followObject", "followGaze"}
    by = {(e.producer, e.consumer) for e in graph.edges}
    # one frame's way from the player to the servos
    for hop in [("scenario", "human_head"), ("human_head", "followFace"),
                ("followFace", "integrator"), ("integrator", "executer"),
                ("executer", "robot_head")]:
        assert hop in by, hop


def test_the_example_graph_shows_the_reflex_path_and_what_steer_creates() -> None:
    graph = config_graph(ROOT / "configs" / "example.toml")
    assert [(e.producer, e.topic.path, e.consumer) for e in graph.priority_path()] == [
        ("startle", "reflex/startle", "executer")]
    dynamic = [n for n in graph.nodes if n.dynamic]
    assert [(n.kind, n.created_by, n.channels) for n in dynamic] == [
        ("example.fixate", "steer", ("head",))]
    text = to_text(graph)
    assert "priority (reflex) path: startle -> reflex/startle -> executer" in text
    assert "    creates example.fixate (created by steer)" in text


def test_graph_drawings() -> None:
    graph = config_graph(ROOT / "configs" / "example.toml")
    dot = render(graph, "dot")
    assert isinstance(dot, str)
    assert 'subgraph cluster_0' in dot and 'label="group motion"' in dot
    assert 'n_startle -> n_t_reflex_startle [color="#d93025"' in dot
    mermaid = render(graph, "mermaid")
    assert isinstance(mermaid, str) and mermaid.startswith("flowchart LR")
    assert "n_startle ==> n_t_reflex_startle" in mermaid
    png = render(graph, "png")  # Graphviz (.ci/debian-packages.txt)
    assert isinstance(png, bytes) and png.startswith(b"\x89PNG\r\n\x1a\n")


@pytest.mark.timeout(300)  # a Python process starts: a minute on a loaded machine
def test_eica_graph_prints_the_text_and_refuses_a_bad_config(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "eica_async", "graph",
                          str(ROOT / "configs" / "example.toml")],
                         capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    assert "group plans" in out.stdout and "acts on channel head" in out.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text('[swarm]\nrobot = "t"\n[[actors]]\nkind = "example.startle"\n'
                   'name = "startle"\n', encoding="utf-8")
    out = subprocess.run([sys.executable, "-m", "eica_async", "graph", str(bad)],
                         capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 2
    assert out.stderr.strip() == (
        f"eica: {bad}: actors[0]: expected a producer of sensor/sound (Sample) for startle "
        "(or the input declared optional), got 'no actor of the config publishes it'")


# --- the declarations hold at run time -----------------------------------------------------
class Undeclared(Process):
    """Publishes on a topic it does not declare, and acts... it cannot (a process)."""

    Params: ClassVar[type[Any]] = ProbeParams
    output_ports = (LEVEL,)

    async def step(self) -> None:
        for topic in (LEVEL, Topic(Category.SENSOR, "other", Sample)):
            try:
                self.publish(topic, Sample(self.now, {"x": 1.0}))
                self.params.log.append("ok")
            except PermissionDenied as exc:
                self.params.log.append(str(exc))
        self.set_attentionality(self.name, 0.0)


class WrongChannel(MotorPlan):
    Params: ClassVar[type[Any]] = ProbeParams
    output_ports = (HEAD,)

    async def step(self) -> None:
        try:
            self.act(ARM, {"x": 1.0})
        except PermissionDenied as exc:
            self.params.log.append(str(exc))
        self.set_attentionality(self.name, 0.0)


def test_publishing_or_acting_outside_the_declared_ports_is_refused() -> None:
    log: list[str] = []
    cfg = config(ActorSpec("t.undeclared", "u", params={"log": log}),
                 ActorSpec("t.wrong", "w", params={"log": log}))
    run_for(make(cfg, {"t.undeclared": Undeclared, "t.wrong": WrongChannel}), 0.05)
    assert "ok" in log
    assert ("u: publishes sensor/other, which Undeclared does not declare in output_ports "
            "(declared: sensor/level)") in log
    assert "w: acts on command/arm, which WrongChannel does not declare in output_ports" in log


class Watcher(Robot):
    Params: ClassVar[type[Any]] = ProbeParams

    async def on_start(self) -> None:
        await super().on_start()
        self.params.log.append(self.commander)


def test_the_executer_watches_the_configs_integrator_by_its_name() -> None:
    log: list[str] = []
    cfg = config(ActorSpec("t.watcher", "robot", params={"log": log}))
    integ = cfg.integrator
    assert integ is not None
    cfg = cfg.replace(integrator=type(integ)(name="blender", rate_hz=integ.rate_hz,
                                             channels=integ.channels))
    node = make(cfg, {"t.watcher": Watcher})
    run_for(node, 0.05)
    assert log == ["blender"]


def test_a_plan_the_control_processes_steer_must_exist(tmp_path: Path) -> None:
    # Look-At-Human & co. steer the plans by the paper's names: a plan renamed in the config
    # would get no intentionality, silently
    text = (ROOT / "configs" / "gaze.toml").read_text(encoding="utf-8")
    assert text.count('name = "followFace"') == 1
    bad = tmp_path / "gaze.toml"
    bad.write_text(text.replace('name = "followFace"', 'name = "follow_face"'),
                   encoding="utf-8")
    (tmp_path / "robovie2.toml").write_text(
        (ROOT / "configs" / "robovie2.toml").read_text(encoding="utf-8"), encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        config_graph(bad)
    assert str(info.value).startswith(
        f"{bad}: actors[2].params.components[5]: expected an actor named 'followFace' for "
        "look_at_human to steer (gaze.look_at_human steers lookAround, followFace, "
        "followObject, followGaze), got 'none (actors: ")


def test_the_graph_draws_the_control_edges() -> None:
    graph = config_graph(ROOT / "configs" / "example.toml")
    assert graph.node("steer").steers == ("sweep", "fixate")
    assert 'n_steer -> n_sweep [style=dotted' in render(graph, "dot")
    assert "n_steer -. control .-> n_fixate" in render(graph, "mermaid")


def test_without_graphviz_a_picture_is_one_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import eica_async._core.graph as graph_module

    monkeypatch.setattr(graph_module.shutil, "which", lambda _name: None)
    graph = config_graph(ROOT / "configs" / "example.toml")
    with pytest.raises(graph_module.GraphvizMissing, match="apt-get install graphviz"):
        render(graph, "svg")
    assert isinstance(render(graph, "dot"), str)  # the source needs no Graphviz
