"""The agents' configs: the study's defaults pinned, range checks, task-dependent settings."""

import dataclasses
import math

import pytest
from conftest import says

from gcrl_bench.cli.main import main
from gcrl_bench.run.plugins import builtin_agents
from gcrl_bench.run.specs import RunSpec, resolved_config

AGENTS = builtin_agents()

# The defaults every run and published record was made with, field order included: a change here
# changes what `config.json` records and what a resumed run accepts.
# fmt: off
LEARNER = {
    "random_episodes": 100, "hidden_size": None, "hidden_layers": 3, "actor_lr": 1e-3,
    "critic_lr": 1e-3, "batch_size": 1024, "buffer_size": 1_000_000, "tau": 0.005,
    "random_eps": 0.3, "noise_eps": 0.2, "relabel_prob": 0.8, "clip_target": True,
    "norm_eps": 1e-4, "norm_clip": 5.0, "obs_clip": 200.0,
}
TD3 = {
    **LEARNER, "actor_delay": 2, "action_l2": 1.0, "huber_delta": 10.0, "target_noise": 0.0,
    "target_noise_clip": 0.5, "n_steps": 1,
}
N3, LAM = {"n_steps": 3}, {"lam": 0.7}
EXPECTILE = {"rho": 0.75, "kappa": 10.0}
DEFAULTS = {
    "her": TD3,
    "mher": {**TD3, **N3},
    "mher-lambda": {**TD3, **N3, **LAM},
    "mmher": {
        **TD3, "random_episodes": 500, **N3, "alpha": 0.5, "model_hidden_size": 256,
        "model_hidden_layers": 8, "model_lr": 1e-3, "model_batch_size": 512, "model_warmup": 500,
        "model_updates_per_batch": 1,
    },
    "is-mher": {**TD3, **N3, **LAM, "pi_noise": 0.2, "pi_noise_clip": 0.5},
    "tmher-lambda": {**TD3, **N3, **LAM},
    "qr-mher": {**TD3, **N3, **LAM, **EXPECTILE},
    "br-mher": {**TD3, **N3, **LAM, **EXPECTILE},
    "wgcsl": {
        **LEARNER, "policy_relabel_prob": 1.0, "adv_clip": 10.0, "eps_min": 0.05,
        "baw_step": None, "baw_max": 80.0, "advantage_queue": 50_000,
    },
}
# fmt: on


@pytest.mark.parametrize("name", list(DEFAULTS))
def test_each_agent_keeps_the_study_defaults_in_their_order(name):
    defaults = dataclasses.asdict(AGENTS[name].Config())
    assert defaults == DEFAULTS[name]
    assert list(defaults) == list(DEFAULTS[name])  # config.json's key order


def test_every_built_in_agent_has_its_defaults_pinned():
    assert set(AGENTS) == set(DEFAULTS)


# -- range checks ------------------------------------------------------------------------------
BAD = [
    ("her", "relabel_prob", 1.5, "0 <= relabel_prob <= 1"),
    ("her", "random_eps", -0.1, "0 <= random_eps <= 1"),
    ("her", "tau", math.nan, "0 <= tau <= 1"),
    ("her", "actor_lr", 0.0, "actor_lr > 0"),
    ("her", "batch_size", 0, "batch_size >= 1, a whole number"),
    ("her", "hidden_size", 0, "hidden_size >= 1, a whole number, or None"),
    ("her", "random_episodes", -1, "random_episodes >= 0, a whole number"),
    ("her", "actor_delay", 0, "actor_delay >= 1, a whole number"),
    ("mher", "n_steps", 0, "n_steps >= 1, a whole number"),
    ("mher", "n_steps", 2.5, "n_steps >= 1, a whole number"),
    ("mher-lambda", "lam", 5.0, "0 <= lam <= 1"),
    ("tmher-lambda", "lam", -0.5, "0 <= lam <= 1"),
    ("is-mher", "lam", math.nan, "0 <= lam <= 1"),
    ("is-mher", "pi_noise", 0.0, "pi_noise > 0"),
    ("qr-mher", "rho", 1.2, "0 <= rho <= 1"),
    ("br-mher", "kappa", -1.0, "kappa > 0"),
    ("br-mher", "lam", 1.01, "0 <= lam <= 1"),
    ("mmher", "alpha", -0.5, "alpha >= 0"),
    ("mmher", "model_batch_size", 0, "model_batch_size >= 1, a whole number"),
    ("wgcsl", "policy_relabel_prob", 2.0, "0 <= policy_relabel_prob <= 1"),
    ("wgcsl", "eps_min", math.nan, "0 <= eps_min <= 1"),
    ("wgcsl", "baw_step", -0.01, "0 <= baw_step <= 100, or None"),
    ("wgcsl", "baw_max", 101.0, "0 <= baw_max <= 100"),
    ("her", "norm_clip", 1e308, "0 < norm_clip <= 1e+06"),  # beyond, torch's float32 overflows
    ("her", "obs_clip", 1e7, "0 < obs_clip <= 1e+06"),
    ("her", "norm_eps", 1e200, "0 < norm_eps <= 1e+06"),
    ("her", "actor_lr", 1e39, "actor_lr > 0, at most 3.403e+38"),  # float32's range
]


@pytest.mark.parametrize(("name", "field", "value", "valid"), BAD)
def test_an_out_of_range_setting_is_refused_naming_field_value_and_range(name, field, value, valid):
    with pytest.raises(ValueError) as error:
        AGENTS[name].Config(**{field: value})
    says(str(error.value), field, repr(value), "out of range", valid)


@pytest.mark.parametrize("value", ["False", 0, None])
def test_a_flag_is_true_or_false_only(value):
    with pytest.raises(ValueError) as error:
        AGENTS["her"].Config(clip_target=value)
    says(str(error.value), "clip_target", repr(value), "true or false")
    assert AGENTS["her"].Config(clip_target=False).clip_target is False


@pytest.mark.parametrize(
    ("name", "settings"),
    [
        ("mher-lambda", {"lam": 0.0}),
        ("br-mher", {"lam": 1.0, "rho": 0.5}),
        ("her", {"relabel_prob": 0.0, "random_eps": 1.0, "random_episodes": 0}),
        ("wgcsl", {"baw_step": 0.0, "hidden_size": 64}),
    ],
)
def test_the_ends_of_each_range_are_accepted(name, settings):
    config = AGENTS[name].Config(**settings)
    assert all(getattr(config, key) == value for key, value in settings.items())


def test_a_bad_set_value_stops_the_command_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", "--agent", "mher-lambda", "--task", "FetchReach", "--budget", "smoke"]
    assert main([*argv, "--set", "lam=5", "--out", str(out), "--no-report"]) == 2
    says(capsys.readouterr().err, "lam", "5.0", "0 <= lam <= 1")
    assert not out.exists()


# -- WGCSL's percentile step per task ------------------------------------------------------------
@pytest.mark.parametrize(
    ("task", "step"),
    [
        ("FetchReach", 0.15),
        ("FetchPush", 0.01),
        ("FetchPickAndPlace", 0.01),
        ("FetchSlide", 0.01),
        ("HandReach", 0.01),
        ("HandManipulateBlockRotateXYZ", 0.01),
        ("SawyerReachXYZ", 0.15),
        ("SawyerPushAndReachEasy", 0.15),
        ("GridEmpty25", 0.15),
        ("GridEmpty50", 0.15),
    ],
)
def test_wgcsl_records_the_public_codes_percentile_step_for_the_task(task, step):
    spec = RunSpec(agent="wgcsl", task=task, seed=1, budget="smoke")
    assert spec.resolved.config.baw_step == step
    assert resolved_config(spec)["config"]["baw_step"] == step  # what config.json records


def test_an_explicit_percentile_step_wins_over_the_tasks():
    spec = RunSpec(
        agent="wgcsl", task="FetchPush", seed=1, budget="smoke", settings=(("baw_step", "0.15"),)
    )
    assert spec.resolved.config.baw_step == 0.15
    assert spec.label == "wgcsl,baw_step=0.15"


@pytest.mark.parametrize("value", ["0.15", "none"])
def test_a_setting_given_at_the_tasks_own_value_is_the_default_run(value):
    spec = RunSpec(
        agent="wgcsl", task="FetchReach", seed=1, budget="smoke", settings=(("baw_step", value),)
    )
    assert spec.label == "wgcsl"
    assert resolved_config(spec) == resolved_config(
        RunSpec(agent="wgcsl", task="FetchReach", seed=1, budget="smoke")
    )


def test_configs_without_task_settings_resolve_unchanged():
    spec = RunSpec(agent="br-mher", task="FetchPush", seed=1, budget="smoke")
    assert spec.resolved.config == AGENTS["br-mher"].Config()


def test_a_continuous_only_setting_keeps_its_default_on_a_discrete_task():
    """Gaussian noise acts on continuous actions only: on the grid it would change the label
    and the folder, not the run."""
    settings = (("noise_eps", "0.5"), ("pi_noise", "0.3"), ("lam", "0.5"))
    grid, fetch = (
        RunSpec(agent="is-mher", task=task, seed=1, settings=settings)
        for task in ("GridEmpty25", "FetchReach")
    )
    assert grid.resolved.unused_settings == ("noise_eps", "pi_noise")
    assert fetch.resolved.unused_settings == ()
    assert grid.label == "is-mher-n3,lam=0.5"
    assert fetch.label == "is-mher-n3,lam=0.5,noise_eps=0.5,pi_noise=0.3"
    defaults = resolved_config(RunSpec(agent="is-mher", task="GridEmpty25", seed=1))["config"]
    config = resolved_config(grid)["config"]
    assert (config["noise_eps"], config["pi_noise"]) == (
        defaults["noise_eps"],
        defaults["pi_noise"],
    )
