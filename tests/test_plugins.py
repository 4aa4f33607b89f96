"""Plug-in agents: entry-point discovery, `--agent module:Class`, clear errors for broken ones."""

import hashlib
import json
import sys
from pathlib import Path

import pytest
from conftest import says

from gcrl_bench.cli.main import main
from gcrl_bench.run import plugins
from gcrl_bench.run.plugins import (
    PluginError,
    agent_class,
    agent_entry_points,
    agent_source,
    builtin_agents,
)
from gcrl_bench.run.records import RunFolder

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "random_agent"


@pytest.fixture
def plugin_path(tmp_path, monkeypatch):
    """A folder on sys.path holding the example agent and a fake installed distribution whose
    entry points the test writes; sys.path and the entry-point cache are restored afterwards."""
    monkeypatch.setattr(sys, "path", [str(tmp_path), str(EXAMPLE), *sys.path])
    agent_entry_points.cache_clear()
    yield tmp_path
    agent_entry_points.cache_clear()


def _install_fake(root: Path, entry_points: dict[str, str]) -> None:
    """What pip leaves in site-packages for a distribution `fake-plugin` with these entry points."""
    info = root / "fake_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-plugin\nVersion: 0.1\n")
    lines = [f"{name} = {value}" for name, value in entry_points.items()]
    (info / "entry_points.txt").write_text("[gcrl_bench.agents]\n" + "\n".join(lines) + "\n")


def test_the_built_in_agents_are_found_through_their_entry_points():
    import tomllib

    from gcrl_bench.baselines.agents.mher_lambda import MHERLambda

    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    declared = pyproject["project"]["entry-points"]["gcrl_bench.agents"]
    found = builtin_agents()
    assert list(found) == sorted(declared)  # pyproject.toml's entry points, by name
    assert all(agent.name == name for name, agent in found.items())
    assert all(plugins.is_builtin(agent_entry_points()[name]) for name in found)
    assert plugins.resolve_agents("all") == sorted(declared)
    assert all(agent.paper.startswith("https://") for agent in found.values())
    assert agent_class("mher-lambda") is MHERLambda


def test_an_installed_plugin_is_found_by_its_entry_point_name(plugin_path, capsys):
    from random_agent import RandomAgent

    _install_fake(plugin_path, {"random": "random_agent:RandomAgent"})
    assert agent_class("random") is RandomAgent
    assert list(plugins.plugin_agents()) == ["random"]
    assert "random" not in plugins.resolve_agents("all")  # `all` is the built-in agents
    assert plugins.resolve_agents("her,random") == ["her", "random"]
    assert main(["list"]) == 0
    out = capsys.readouterr().out.splitlines()
    line = out[out.index("plug-in agents:") + 1]  # its docstring's first line, and where it is
    assert line.split()[0] == "random" and "uniformly random policy" in line
    assert line.endswith("(random_agent:RandomAgent)")


def test_a_plugins_code_is_named_by_its_class_file_hash_and_distribution(plugin_path):
    """What a plug-in run records as its agent_code; a built-in's code is gcrl-bench's commit."""
    _install_fake(plugin_path, {"random": "random_agent:RandomAgent"})
    (plugin_path / "fake_plugin-0.1.dist-info" / "top_level.txt").write_text("random_agent\n")
    source = (EXAMPLE / "random_agent.py").read_bytes()
    assert agent_source(agent_class("random")) == {
        "agent": "random_agent:RandomAgent",
        "sha256": hashlib.sha256(source).hexdigest(),
        "distribution": "fake-plugin 0.1",
    }
    assert agent_source(agent_class("her")) is None
    (plugin_path / "mine.py").write_text(source.decode().replace("RandomAgent", "Mine"))
    mine = agent_source(agent_class("mine:Mine"))  # a module no distribution installed
    assert mine["distribution"] is None and mine["sha256"] != hashlib.sha256(source).hexdigest()


def test_a_plugin_that_fails_to_import_names_its_entry_point_and_the_error(plugin_path, capsys):
    (plugin_path / "broken_agent.py").write_text("import not_a_module_anywhere\n")
    _install_fake(plugin_path, {"broken": "broken_agent:Agent"})
    with pytest.raises(PluginError) as error:
        agent_class("broken")
    message = str(error.value)
    assert "entry point 'broken' = 'broken_agent:Agent'" in message
    assert "distribution fake-plugin 0.1" in message
    assert "ModuleNotFoundError: No module named 'not_a_module_anywhere'" in message
    assert (
        main(["run", "--agent", "broken", "--budget", "smoke", "--out", str(plugin_path / "r")])
        == 2
    )
    assert "failed to load" in capsys.readouterr().err


def test_a_plugin_that_is_not_an_agent_is_refused(plugin_path):
    _install_fake(plugin_path, {"notagent": "json:dumps"})
    with pytest.raises(PluginError) as error:
        agent_class("notagent")
    says(str(error.value), "'notagent'", "not a subclass", "gcrl_bench.baselines.agent.Agent")


def test_an_agent_whose_config_is_no_agent_config_is_refused(plugin_path):
    (plugin_path / "noconfig.py").write_text(
        "from random_agent import RandomAgent\n\n\n"
        "class NoConfig(RandomAgent):\n    Config = None\n"
    )
    with pytest.raises(PluginError) as error:
        agent_class("noconfig:NoConfig")
    says(str(error.value), "noconfig:NoConfig", "Config is None", "a dataclass", "AgentConfig")


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ("uniform,lam=0.5", ("draw='uniform,lam=0.5'", "a comma or an equals sign")),
        ("a/b", ("draw='a/b'", "a slash")),
    ],
)
def test_a_text_setting_that_would_garble_the_runs_label_is_refused(
    plugin_path, tmp_path, capsys, value, expected
):
    (plugin_path / "named.py").write_text(
        "from dataclasses import dataclass\n\n"
        "from random_agent import RandomAgent, RandomConfig\n\n\n"
        "@dataclass\nclass NamedConfig(RandomConfig):\n    draw: str = 'uniform'\n\n\n"
        "class Named(RandomAgent):\n    Config = NamedConfig\n"
    )
    out = tmp_path / "r"
    argv = ["run", "--agent", "named:Named", "--task", "FetchReach", "--budget", "smoke"]
    assert main([*argv, "--set", f"draw={value}", "--out", str(out)]) == 2
    says(capsys.readouterr().err, *expected)
    assert not out.exists()


def test_an_agent_class_left_abstract_is_refused_before_any_run(tmp_path, capsys):
    out = tmp_path / "r"
    argv = ["run", "--agent", "gcrl_bench.baselines.agent:Agent", "--budget", "smoke"]
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    says(err, "gcrl_bench.baselines.agent:Agent", "abstract", "act, load_state_dict, state_dict")
    says(err, "store, train", "implement them")
    assert not out.exists()


def test_a_plugin_named_like_a_built_in_is_a_clash(plugin_path):
    _install_fake(plugin_path, {"her": "random_agent:RandomAgent"})
    with pytest.raises(PluginError) as error:
        agent_class("mher")  # any lookup: the registry as a whole is ambiguous
    message = str(error.value)
    says(message, "two agents are named 'her'", "rename one of them")  # the clash, the fix
    says(message, "'gcrl_bench.baselines.agents.her:HER'", "distribution gcrl-bench")  # both
    says(message, "'random_agent:RandomAgent'", "distribution fake-plugin 0.1")  # named, where


@pytest.mark.parametrize(
    "path, expected",
    [
        ("no_such_module:Agent", ("cannot import", "'no_such_module'", "importable")),
        ("random_agent:NoSuchClass", ("'random_agent'", "random_agent.py", "no 'NoSuchClass'")),
    ],
)
def test_a_bad_module_class_path_says_what_is_wrong(plugin_path, path, expected):
    with pytest.raises(PluginError) as error:
        agent_class(path)
    says(str(error.value), f"--agent {path}", *expected)


def test_the_example_agent_runs_through_module_class_from_its_folder(tmp_path, monkeypatch):
    """The guide's first command: `gcrl-bench run --agent random_agent:RandomAgent`, run from the
    folder holding random_agent.py, which is found without an install (the current directory)."""
    monkeypatch.setattr(sys, "path", list(sys.path))
    monkeypatch.delitem(sys.modules, "random_agent", raising=False)
    monkeypatch.chdir(EXAMPLE)
    out = tmp_path / "results"
    argv = [
        "run",
        "--agent",
        "random_agent:RandomAgent",
        "--task",
        "FetchReach",
        "--seed",
        "111",
        "--budget",
        "smoke",
        "--out",
        str(out),
        "--no-report",
    ]
    assert main(argv) == 0
    folder = RunFolder(out, "FetchReach", "random_agent.RandomAgent", 111)
    config = json.loads(folder.config.read_text())
    assert config["agent"] == "random_agent:RandomAgent" and config["budget"]["name"] == "smoke"
    sha256 = hashlib.sha256((EXAMPLE / "random_agent.py").read_bytes()).hexdigest()
    assert config["agent_code"] == {
        "agent": "random_agent:RandomAgent",
        "sha256": sha256,
        "distribution": None,
    }
    assert len(folder.read_epochs()) == 2
    final = folder.read_final()
    assert final["bias"] == {}  # no Q function, so no ISB/TSB
    assert 0.0 <= final["success_rate"] <= 1.0


_CHECKED = """
import numpy as np
from random_agent import RandomAgent


class NoRestore(RandomAgent):
    def load_state_dict(self, state):
        raise RuntimeError("restore not written yet")


class Unseeded(RandomAgent):
    def train(self, batches):
        return {"noise": float(np.random.default_rng().random())}


class ExploresUnseeded(RandomAgent):  # its records come from its seeded test episodes alone
    def act(self, obs, goal, mode):
        if mode != "explore":
            return super().act(obs, goal, mode)
        seeded, self.rng = self.rng, np.random.default_rng()
        try:
            return super().act(obs, goal, mode)
        finally:
            self.rng = seeded


class LosesItsStep(RandomAgent):  # a counter the checkpoint forgets
    steps = 0

    def train(self, batches):
        self.steps += 1
        return {"steps": float(self.steps)}
"""


@pytest.mark.parametrize(
    ("agent", "expected"),
    [
        # each: the check's line (by its name), then what it must say
        ("random_agent:RandomAgent", [("repeats under its seed", ": ok"), ("resumes", ": ok")]),
        ("checked:NoRestore", [("resumes", "failed", "RuntimeError", "restore not written")]),
        ("checked:Unseeded", [("repeats under its seed", "differs", "epoch 1", "train.noise")]),
        (
            "checked:ExploresUnseeded",
            [("repeats under its seed", "states its episodes passed through", "epoch 1", "act")],
        ),
        (
            "checked:LosesItsStep",
            # epoch 2's mean over its two cycles: steps 3 and 4 straight, 1 and 2 resumed
            [("resumes", "differs", "epoch 2", "train.steps", "3.5 then 1.5")],
        ),
    ],
)
def test_check_tells_an_agent_that_repeats_and_resumes_from_one_that_does_not(
    plugin_path, capsys, agent, expected
):
    (plugin_path / "checked.py").write_text(_CHECKED)
    code = main(["check", agent, "--task", "GridEmpty25"])
    out = capsys.readouterr().out
    for check, *parts in expected:
        line = next((line for line in out.splitlines() if check in line), out)
        says(line, "GridEmpty25", check, *parts)
    assert code == (0 if agent.startswith("random_agent") else 1)


def test_the_guides_shared_learner_example_gives_mhers_records(plugin_path):
    from gcrl_bench.baselines.agents.mher import MHER
    from gcrl_bench.envs import task_spec
    from gcrl_bench.run.budgets import get_budget
    from gcrl_bench.run.trainer import Trainer

    guide = (EXAMPLE.parents[1] / "docs" / "writing-an-agent.md").read_text()
    section = guide[guide.index("### On the shared learner") :]
    code = section[section.index("```python\n") + 10 : section.index("```\n", 10)]
    (plugin_path / "guide_agent.py").write_text(code)
    records = []
    for cls in (agent_class("guide_agent:MyAgent"), MHER):
        agent = cls(task_spec("FetchReach"), cls.Config(), seed=3)
        with Trainer(agent, get_budget("smoke"), seed=3) as trainer:
            records.append([trainer.run_epoch().to_dict() | {"wall_time": 0} for _ in range(2)])
    assert records[0] == records[1]


LIGHT_COMMANDS = """
import sys
from gcrl_bench.cli.main import main
codes = [main(["list"]), main(["run", "--agent", "her,hre"]), main(["run", "--task", "Fetchreach"])]
print(codes, sorted(m for m in ("torch", "rliable", "scipy.stats") if m in sys.modules))
"""


def test_listing_and_a_typo_answer_without_importing_torch():
    # `gcrl-bench list` and a misspelt agent or task took 7 s: torch and rliable loaded first
    import subprocess

    done = subprocess.run(
        [sys.executable, "-c", LIGHT_COMMANDS], capture_output=True, text=True, timeout=120
    )
    assert done.stdout.splitlines()[-1] == "[0, 2, 2] []", done.stderr[-2000:]
    assert "unknown agent 'hre'" in done.stderr and "'FetchReach'" in done.stderr
    # and `list` says what each agent is, from its docstring, without running its code
    line = next(line for line in done.stdout.splitlines() if line.split()[:1] == ["br-mher"])
    assert "BR-MHER: truncated MHER(lambda)" in line
