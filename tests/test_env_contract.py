"""The goal-env contract, checked on every task of the registry."""

import dataclasses
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from conftest import says

from gcrl_bench import envs

ALL_TASKS = envs.tasks()


def _random_action(env, rng):
    spec = env.task
    if spec.discrete:
        return int(rng.integers(spec.action_dim))
    return rng.uniform(-1, 1, size=spec.action_dim).astype(np.float32)


def _rollout(env, seed, steps):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for _ in range(steps):
        obs, reward, *_ = env.step(_random_action(env, rng))
        observations.append(obs)
        rewards.append(reward)
    return observations, rewards


@pytest.fixture(scope="module", params=ALL_TASKS)
def env(request):
    env = envs.make(request.param)
    yield env
    env.close()


def test_shapes_and_spaces_match_the_spec(env):
    spec = env.task
    obs, info = env.reset(seed=0)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert obs["observation"].shape == (spec.obs_dim,)
    assert obs["achieved_goal"].shape == (spec.goal_dim,)
    assert obs["desired_goal"].shape == (spec.goal_dim,)
    for key, value in obs.items():
        assert np.issubdtype(value.dtype, np.floating), key
        assert env.observation_space[key].shape == value.shape
    if spec.discrete:
        assert isinstance(env.action_space, gym.spaces.Discrete)
        assert env.action_space.n == spec.action_dim
    else:
        assert env.action_space.shape == (spec.action_dim,)
    assert spec.gamma == pytest.approx(1 - 1 / spec.horizon)


def test_episode_truncates_exactly_at_the_horizon_and_never_terminates(env):
    rng = np.random.default_rng(0)
    env.reset(seed=1)
    for t in range(1, env.task.horizon + 1):
        obs, reward, terminated, truncated, info = env.step(_random_action(env, rng))
        assert terminated is False
        assert truncated == (t == env.task.horizon), f"step {t}"
        assert reward in (0.0, -1.0)
        assert "is_success" in info
        assert (info["is_success"] == 1.0) == (reward == 0.0)
        # the step's reward is the reward function of the step's goals
        assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward
        np.testing.assert_array_equal(
            env.task.obs_to_goal(obs["observation"]), obs["achieved_goal"]
        )


def test_reset_says_whether_its_goal_is_reached_already(env):
    # HandReach sets a tenth of its goals to the hand's start, so some resets begin reached
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        assert isinstance(info["is_success"], float)
        reward = env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert (info["is_success"] == 1.0) == (reward == 0.0)


def test_compute_reward_is_vectorized_over_any_batch_shape(env):
    observations, rewards = _rollout(env, seed=2, steps=6)
    achieved = np.stack([o["achieved_goal"] for o in observations[1:]]).reshape(2, 3, -1)
    desired = np.stack([o["desired_goal"] for o in observations[1:]]).reshape(2, 3, -1)
    batched = env.compute_reward(achieved, desired, None)
    assert batched.shape == (2, 3) and batched.dtype == np.float32
    np.testing.assert_array_equal(batched.ravel(), np.array(rewards, dtype=np.float32))
    # a goal equal to the achieved goal is reached; relabelling relies on it
    reached = env.compute_reward(achieved, achieved, None)
    np.testing.assert_array_equal(reached, np.zeros((2, 3)))
    assert not np.signbit(reached).any()  # 0.0, not gymnasium-robotics' -0.0


@pytest.mark.parametrize("name", ALL_TASKS)
def test_a_goal_with_a_nan_or_an_infinity_is_never_reached(name):
    env = envs.make(name)  # its own: a reset changes the Hand's later steps in their last bits
    obs, _ = env.reset(seed=0)
    goal = obs["achieved_goal"]
    for bad in (np.nan, np.inf):
        broken = goal.copy()
        broken[0] = bad
        assert env.compute_reward(broken, goal, None) == -1.0
        assert env.compute_reward(goal, broken, None) == -1.0
        assert env.compute_reward(broken, broken, None) == -1.0
        batch = np.stack([goal, broken, goal])
        np.testing.assert_array_equal(env.compute_reward(batch, batch, None), [0.0, -1.0, 0.0])
    env.close()


def test_same_seed_same_trajectory(env):
    first_obs, first_rewards = _rollout(env, seed=3, steps=20)
    again_obs, again_rewards = _rollout(env, seed=3, steps=20)
    for a, b in zip(first_obs, again_obs, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    assert first_rewards == again_rewards
    other_obs, _ = _rollout(env, seed=4, steps=0)
    assert not np.array_equal(other_obs[0]["desired_goal"], first_obs[0]["desired_goal"])


def test_make_seed_seeds_the_first_reset():
    a = envs.make("FetchReach", seed=7).reset()[0]
    b = envs.make("FetchReach", seed=7).reset()[0]
    np.testing.assert_array_equal(a["desired_goal"], b["desired_goal"])


def test_wrong_action_shape_is_a_clear_error(env):
    env.reset(seed=0)
    if env.task.discrete:
        with pytest.raises(ValueError, match="out of range"):
            env.step(env.task.action_dim)
        with pytest.raises(ValueError, match="integer action"):
            env.step(np.zeros(2))
    else:
        with pytest.raises(ValueError, match=rf"shape \({env.task.action_dim},\)"):
            env.step(np.zeros(env.task.action_dim + 1))
        for bad in (np.nan, np.inf):
            action = np.zeros(env.task.action_dim)
            action[-1] = bad
            with pytest.raises(ValueError) as error:
                env.step(action)
            says(str(error.value), env.task.name, "action", str(bad), "not finite")


def test_a_step_before_the_first_reset_is_a_clear_error():
    for name in ("FetchReach", "GridEmpty25", "SawyerReachXYZ"):
        env = envs.make(name, seed=0)
        with pytest.raises(RuntimeError) as error:
            env.step(env.action_space.sample())
        says(str(error.value), name, "call reset()", "step")
        env.reset()
        env.step(env.action_space.sample())


@pytest.mark.parametrize("name", ALL_TASKS)
def test_a_render_before_the_first_reset_is_a_clear_error(name):
    env = envs.make(name, render_mode="rgb_array")
    with pytest.raises(RuntimeError) as error:
        env.render()
    says(str(error.value), name, "call reset()", "render()")
    env.close()


@pytest.mark.parametrize("name", ["FetchReach", "HandReach", "GridEmpty25", "SawyerReachXYZ"])
def test_an_unknown_render_mode_is_refused_when_the_task_is_made(name):
    with pytest.raises(ValueError) as error:
        envs.make(name, render_mode="bogus")
    says(str(error.value), "render_mode", "'bogus'", "None", "'rgb_array'")


def test_unknown_task_names_the_valid_ones_and_the_closest():
    with pytest.raises(envs.UnknownNameError) as error:
        envs.make("FetchPickPlace")
    message = str(error.value)
    assert "Did you mean 'FetchPickAndPlace'?" in message
    for name in ALL_TASKS:
        assert name in message


def test_a_suite_or_no_name_given_as_a_task_is_a_clear_error():
    with pytest.raises(envs.UnknownNameError) as error:
        envs.make("fetch")
    says(str(error.value), "'fetch'", "suite of 4 tasks", "suites()['fetch']", "FetchReach")
    for bad in (None, 3):
        with pytest.raises(TypeError) as error:
            envs.make(bad)
        says(str(error.value), "name (a str)", "TaskSpec", f"got {bad!r}")


def test_suites_name_known_tasks():
    suites = envs.suites()
    assert len(suites["suite"]) == 8
    assert envs.resolve_tasks("quick,FetchReach") == list(suites["quick"])
    for names in suites.values():
        assert set(names) <= set(ALL_TASKS)
    with pytest.raises(envs.UnknownNameError, match="Valid tasks and suites"):
        envs.resolve_tasks("suit")
    with pytest.raises(TypeError, match="tasks are selected by a str"):
        envs.resolve_tasks(None)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"horizon": 0}, ("'FetchReach'", "horizon", "got 0", "whole number of at least 1")),
        ({"obs_dim": 2.5}, ("'FetchReach'", "obs_dim", "got 2.5", "whole number of at least 1")),
        ({"action_kind": "box"}, ("'FetchReach'", "action_kind", "'box'", "continuous, discrete")),
        ({"family": "mine"}, ("'FetchReach'", "family", "'mine'", "fetch, hand, sawyer, grid")),
        ({"entry_point": "robotics"}, ("entry_point", "'robotics'", "'package.module:function'")),
        ({"entry_point": None}, ("entry_point", "got None", "'package.module:function'")),
        ({"name": None}, ("TaskSpec name None", "folders", "Gymnasium id", "letters, digits")),
        ({"name": "my/task"}, ("TaskSpec name 'my/task'", "letters, digits, '.', '_' or '-'")),
    ],
)
def test_a_task_spec_out_of_its_ranges_is_refused(change, message):
    with pytest.raises(ValueError) as error:
        dataclasses.replace(envs.task_spec("FetchReach"), **change)
    says(str(error.value), *message)


@pytest.mark.parametrize(
    "task, change, message",
    [
        ("FetchReach", {"obs_dim": 7}, ("obs_dim 7", "observations have shape (10,)")),
        ("HandReach", {"goal_dim": 3}, ("goal_dim 3", "goals have shape (15,)")),
        ("GridEmpty25", {"action_dim": 4}, ("action_dim 4", "actions have shape")),
    ],
)
def test_a_task_spec_that_does_not_describe_its_env_is_refused_when_made(task, change, message):
    spec = dataclasses.replace(envs.task_spec(task), **change)
    with pytest.raises(ValueError) as error:
        envs.make(spec)
    says(str(error.value), f"TaskSpec '{task}'", *message)
    assert envs.task_spec(spec) is spec


def test_gym_make_builds_the_registered_ids():
    env = gym.make("gcrl_bench/FetchReach-v0")
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape == (10,)


@pytest.mark.parametrize("name", ["FetchReach", "HandReach", "SawyerReachXYZ", "GridEmpty25"])
def test_a_made_task_s_spec_is_its_registration_and_builds_it_again(name):
    made = envs.make(name, render_mode="rgb_array")
    assert made.spec.id == f"gcrl_bench/{name}-v0"
    assert made.spec.max_episode_steps == gym.spec(made.spec.id).max_episode_steps
    assert made.spec.max_episode_steps == envs.task_spec(name).horizon
    assert made.spec.kwargs == {"render_mode": "rgb_array"}
    again = gym.make(made.spec)
    assert again.render_mode == "rgb_array"
    first, _ = made.reset(seed=5)
    second, _ = again.reset(seed=5)
    for key in first:
        np.testing.assert_array_equal(first[key], second[key])


def test_no_kwarg_of_gym_make_builds_another_task_under_an_id():
    with pytest.raises(ValueError) as error:
        gym.make("gcrl_bench/GridEmpty25-v0", task_name="GridEmpty50")
    says(str(error.value), "GridEmpty25", "task_name", "not an option", "render_mode, tile_size")
    with pytest.raises(TypeError, match="multiple values for argument 'task'"):
        gym.make("gcrl_bench/GridEmpty25-v0", task="GridEmpty50")


def test_make_refuses_another_value_of_the_task_s_own_settings_and_a_bad_seed():
    with pytest.raises(ValueError) as error:
        envs.make("GridEmpty25", size=4)  # a 4x4 grid named GridEmpty25, with its horizon
    says(str(error.value), "GridEmpty25", "size", "task's own (size=25)", "give its TaskSpec")
    with pytest.raises(ValueError) as error:
        envs.make("FetchReach", env_id="FetchPush-v4")
    message = str(error.value)
    says(message, "FetchReach", "env_id", "(env_id='FetchReach-v4')", "give its TaskSpec")
    assert "grid_task" not in message  # no grid_task example off the grid
    for seed in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError) as error:
            envs.make("GridEmpty25", seed=seed)
        says(str(error.value), f"seed {seed!r}", "whole number of at least 0")


def test_a_numpy_integer_seed_is_taken_as_a_seed():
    a = envs.make("GridEmpty25", seed=np.int64(3)).reset()[0]
    b = envs.make("GridEmpty25", seed=3).reset()[0]
    np.testing.assert_array_equal(a["desired_goal"], b["desired_goal"])
    c = envs.make("SawyerReachXYZ").reset(seed=np.int64(3))[0]
    d = envs.make("SawyerReachXYZ").reset(seed=3)[0]
    np.testing.assert_array_equal(c["desired_goal"], d["desired_goal"])


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_reset_refuses_a_bad_seed_as_make_does(seed):
    env = envs.make("GridEmpty25")
    with pytest.raises(ValueError) as error:
        env.reset(seed=seed)
    says(str(error.value), "GridEmpty25", f"seed {seed!r}", "whole number of at least 0")


@pytest.mark.parametrize(
    ("name", "option"),
    [
        ("FetchReach", "width"),
        ("HandReach", "height"),
        ("SawyerReachXYZ", "width"),
        ("SawyerPushAndReachEasy", "height"),
        ("GridEmpty25", "tile_size"),
    ],
)
@pytest.mark.parametrize("size", ["64", 0, 2.5, True])
def test_a_bad_image_size_is_refused_when_the_task_is_made(name, option, size):
    with pytest.raises(ValueError) as error:
        envs.make(name, render_mode="rgb_array", **{option: size})
    says(str(error.value), f"{option}={size!r}", "whole number of pixels", "1 or more")


def test_an_unknown_sawyer_camera_is_refused_when_the_task_is_made():
    with pytest.raises(ValueError) as error:
        envs.make("SawyerReachXYZ", render_mode="rgb_array", camera="nope")
    says(str(error.value), "SawyerReachXYZ", "camera 'nope'", "topview, corner, ")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"reward_type": "dense"}, ("reward_type='dense'", "reward_type='sparse'")),
        (
            {"distance_threshold": 0.5},
            ("distance_threshold", "change the task", "render_mode, width, height"),
        ),
    ],
)
@pytest.mark.parametrize("name", ["FetchReach", "HandReach"])
def test_a_robotics_task_takes_rendering_options_only(name, options, message):
    with pytest.raises(ValueError) as error:
        envs.make(name, **options)
    says(str(error.value), name, *message)
    with pytest.raises(ValueError) as error:
        gym.make(envs.task_spec(name).gym_id, **options)
    says(str(error.value), name, *message)
    rendered = envs.make(name, width=64, height=48, default_camera_config={}, reward_type="sparse")
    assert (rendered.unwrapped.width, rendered.unwrapped.height) == (64, 48)


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("SawyerReachXYZ", "render_mode, width, height, camera"),
        ("SawyerPushAndReachEasy", "hand_only_reward, render_mode, width, height, camera"),
        ("GridEmpty25", "render_mode, tile_size"),
    ],
)
def test_an_option_a_task_lacks_is_refused_naming_those_it_takes(name, options):
    with pytest.raises(ValueError) as error:
        envs.make(name, max_episode_steps=10)
    says(str(error.value), name, "max_episode_steps", "not an option", f"it takes {options}")
    assert str(error.value).endswith(options)  # those it takes, and no others
    with pytest.raises(ValueError) as error:
        gym.make(envs.task_spec(name).gym_id, reward_type="dense", foo=1)
    says(str(error.value), name, "foo, reward_type", "not options", f"it takes {options}")


@pytest.mark.parametrize(
    "name", [t for t in ALL_TASKS if envs.task_spec(t).family in ("sawyer", "grid")]
)
def test_a_copy_made_mid_episode_goes_on_as_the_original(name):
    import copy
    import pickle

    env = envs.make(name)
    rng = np.random.default_rng(0)
    env.reset(seed=5)
    for _ in range(3):
        env.step(_random_action(env, rng))
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    actions = [_random_action(env, rng) for _ in range(10)]
    expected = [env.step(action) for action in actions]
    for twin in copies:  # a Sawyer copy's hand used to stay where it was when copied
        for action, (obs, reward, *_, info) in zip(actions, expected, strict=True):
            twin_obs, twin_reward, *_, twin_info = twin.step(action)
            for key in obs:
                np.testing.assert_array_equal(twin_obs[key], obs[key])
            assert (twin_reward, twin_info["is_success"]) == (reward, info["is_success"])


@pytest.mark.parametrize("name", ["FetchReach", "HandReach"])
def test_a_copy_of_a_robotics_env_is_a_new_env_that_asks_for_a_reset(name):
    import copy
    import pickle

    env = envs.make(name)
    env.reset(seed=5)
    action = np.zeros(env.task.action_dim, np.float32)
    # gymnasium-robotics rebuilds its envs from their constructor arguments
    for twin in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        with pytest.raises(RuntimeError, match="call reset"):  # was upstream's AssertionError
            twin.step(action)
        obs, _ = twin.reset(seed=5)
        np.testing.assert_array_equal(obs["desired_goal"], env.reset(seed=5)[0]["desired_goal"])
        twin.step(action)


def test_an_unregistered_task_has_no_spec():
    assert envs.make(envs.grid_task(9)).spec is None
    variant = dataclasses.replace(envs.task_spec("GridEmpty25"), description="a variant")
    assert envs.make(variant).spec is None


def test_importing_the_envs_does_not_import_torch():
    code = "import sys, gcrl_bench.envs; print('torch' in sys.modules)"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "False"


def test_building_a_fetch_task_prints_nothing():
    # gymnasium-robotics' import-time notice about Adroit envs would head every run's output
    code = "from gcrl_bench import envs; envs.make('FetchReach', seed=0).reset()"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout == ""
    assert result.stderr == ""


ROBOTICS_TASKS = [t for t in ALL_TASKS if envs.task_spec(t).family in ("fetch", "hand")]


@pytest.mark.parametrize("task", ROBOTICS_TASKS)
def test_indexed_joint_reads_give_the_stock_observations_to_the_bit(task):
    # the adapter reads the robot's joints through index arrays; gym.make's env is the stock one
    from gcrl_bench.envs.robotics import make_robotics_env, stock_robotics_env

    env_id = envs.task_spec(task).kwargs["env_id"]
    fast, stock = make_robotics_env(env_id), stock_robotics_env(env_id)
    assert fast._utils._indexed and not hasattr(stock._utils, "_indexed")
    names = fast._model_names.joint_names  # the fast path needs the env to pass this very tuple
    assert fast._model_names.joint_names is names
    rng = np.random.default_rng(0)
    for episode in range(2):
        observed = [fast.reset(seed=episode)[0], stock.reset(seed=episode)[0]]
        for _ in range(20):
            action = rng.uniform(-1, 1, fast.action_space.shape)
            observed += [fast.step(action)[0], stock.step(action)[0]]
        for ours, theirs in zip(observed[::2], observed[1::2], strict=True):
            for key in ours:
                np.testing.assert_array_equal(ours[key], theirs[key], err_msg=key)
                assert ours[key].dtype == theirs[key].dtype


def _pick_and_place(obs: np.ndarray, goal: np.ndarray, phase: dict) -> np.ndarray:
    """A scripted grasp: above the block with the gripper open, down to it, close, carry the
    block to the goal. Fetch's observation starts with the gripper's and the block's positions
    and the two finger widths; an action is a gripper displacement and the fingers' command."""
    grip, block = obs[0:3], obs[3:6]
    fingers = 1.0  # open
    if phase["name"] == "above":
        target = block + [0.0, 0.0, 0.05]
        if np.linalg.norm((target - grip)[:2]) < 0.01 and abs(target[2] - grip[2]) < 0.02:
            phase["name"] = "down"
    elif phase["name"] == "down":
        target = block
        if np.linalg.norm(target - grip) < 0.01:
            phase["name"], phase["closing"] = "close", 0
    elif phase["name"] == "close":
        target, fingers = grip, -1.0
        phase["closing"] += 1
        if phase["closing"] == 4:
            phase["name"] = "carry"
    else:
        target, fingers = goal + (grip - block), -1.0
    return np.append(np.clip(10 * (target - grip), -1, 1), fingers).astype(np.float32)


def test_fetch_pick_and_place_is_solvable_within_its_horizon_and_threshold():
    """The task as the suite builds it can be solved, goals in the air included: a scripted
    grasp succeeds in every episode, while a policy that never moves succeeds by chance only."""
    env = envs.make("FetchPickAndPlace", seed=0)
    scripted, already_there, in_the_air = [], [], 0
    for _ in range(10):
        obs, _ = env.reset()
        block, goal = obs["observation"][3:6], obs["desired_goal"]
        already_there.append(np.linalg.norm(goal - block) < 0.05)  # success if it never moved
        in_the_air += goal[2] > block[2] + 0.05
        phase = {"name": "above"}
        for _ in range(env.task.horizon):
            action = _pick_and_place(obs["observation"], obs["desired_goal"], phase)
            obs, _, _, _, info = env.step(action)
        scripted.append(info["is_success"])
    assert np.mean(scripted) == 1.0
    assert in_the_air >= 3  # about half of the goals are above the table, as in Fetch
    assert np.mean(already_there) <= 0.2
