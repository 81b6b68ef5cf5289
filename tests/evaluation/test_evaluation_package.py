from __future__ import annotations

import subprocess
import sys

import actors.evaluation as evaluation


def test_all_lists_exactly_the_public_names() -> None:
    public = {n for n in dir(evaluation) if not n.startswith("_")} - {"annotations"}
    modules = {n for n in public if type(getattr(evaluation, n)).__name__ == "module"}
    assert set(evaluation.__all__) == public - modules
    assert sorted(evaluation.__all__) == sorted(set(evaluation.__all__))
    for name in evaluation.__all__:  # every lazy name resolves to its submodule's object
        assert hasattr(evaluation, name), name


def test_the_command_imports_no_plotting_before_its_runs() -> None:
    """`eica evaluate` starts its workers first: its command module does not import the
    report's matplotlib (about a second) until the runs are done."""
    code = ("import sys, actors.evaluation.cli; "
            "print(sorted(m for m in sys.modules if m.startswith('matplotlib'))[:1])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "[]"


def test_the_command_module_leaves_the_run_code_to_after_the_workers_start() -> None:
    """The fork server is started before the command imports the swarm and the generator
    (docs/decisions/0176): importing the command module imports neither."""
    code = ("import sys, actors.evaluation.cli; "
            "print(sorted(m for m in sys.modules if m.startswith(('actors.gaze', "
            "'actors.scenario', 'actors.evaluation.runs', 'actors.evaluation.evaluate'))))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "[]"


def test_the_package_names_load_on_use_and_evaluate_stays_the_function() -> None:
    code = ("import sys, actors.evaluation as e, actors.evaluation.evaluate; "
            "from actors.evaluation import evaluate, Plan; "
            "print(callable(evaluate) and not isinstance(evaluate, type(sys)), "
            "e.evaluate is evaluate, Plan.__module__)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.split() == ["True", "True", "actors.evaluation.evaluate"]
