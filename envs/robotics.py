"""Fetch and Hand tasks: thin adapters over gymnasium-robotics."""

from __future__ import annotations

import contextlib
import io
import sys

import gymnasium as gym
import mujoco

from gcrl_bench.envs.spec import check_image_size

# gymnasium-robotics 1.4.2 prints this notice on import; it is about Adroit envs, which the
# suite does not use, and would otherwise head every run's output (once per worker).
_ADROIT_NOTICE = "AdroitHandRelocateDense-v1, AdroitHandHammerDense-v1, AdroitHandDoorDense-v1"


def _import_gymnasium_robotics():
    """Imports gymnasium_robotics, passing on everything it prints but the Adroit notice."""
    printed = io.StringIO()
    try:
        with contextlib.redirect_stderr(printed):
            import gymnasium_robotics
    finally:  # what a failing import printed matters most
        for line in printed.getvalue().splitlines(keepends=True):
            if not line.startswith(_ADROIT_NOTICE):
                sys.stderr.write(line)
    return gymnasium_robotics


def make_robotics_env(env_id: str, **kwargs) -> gym.Env:
    """Builds a gymnasium-robotics goal env without gymnasium's wrappers.

    GoalTask enforces the horizon itself, so the TimeLimit, order and checker wrappers of
    `gym.make` would only add a Python call per step.
    """
    _check_options(env_id, kwargs)
    env = stock_robotics_env(env_id, **kwargs)
    render_mode, modes = kwargs.get("render_mode"), env.metadata["render_modes"]
    if render_mode not in (None, *modes):  # gymnasium-robotics would fail only at render()
        env.close()
        raise ValueError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
    env._utils = _IndexedRobotJoints(env._utils, env.model, env._model_names.joint_names)
    return env


RENDER_OPTIONS = ("render_mode", "width", "height", "default_camera_config")


def _check_options(env_id: str, options: dict) -> None:
    """Only the rendering may be chosen: the task's rewards and success are 0/-1 sparse and the
    rest of its dynamics fixed (other keys would make another task under the same name)."""
    if options.get("reward_type", "sparse") != "sparse":
        raise ValueError(
            f"{env_id}: reward_type={options['reward_type']!r}, but every gcrl-bench task rewards "
            "0 on success and -1 otherwise (reward_type='sparse')"
        )
    if unknown := sorted(set(options) - {*RENDER_OPTIONS, "reward_type"}):
        raise ValueError(
            f"{env_id}: {', '.join(unknown)} would change the task; it takes "
            f"{', '.join(RENDER_OPTIONS)} only"
        )
    check_image_size(env_id, **{key: options[key] for key in ("width", "height") if key in options})


def stock_robotics_env(env_id: str, **kwargs) -> gym.Env:
    """gymnasium-robotics' own env, unwrapped and unchanged: what the adapter is measured and
    checked against."""
    gym.register_envs(_import_gymnasium_robotics())
    return gym.make(env_id, disable_env_checker=True, **kwargs).unwrapped


class _IndexedRobotJoints:
    """gymnasium-robotics' `mujoco_utils`, with `robot_get_obs` reading the robot's joints through
    index arrays found once.

    The stock function looks every joint up by name on every step, a fifth of a Fetch step's time.
    This one returns the same arrays (tests/test_env_contract.py checks it, and that the private
    attributes it relies on hold in the pinned gymnasium-robotics), and applies only where every
    robot joint is a hinge or a slide; anything else goes to the stock module.
    """

    def __init__(self, utils, model, joint_names: tuple[str, ...]):
        self._stock = utils
        self._names = joint_names
        ids = [model.joint(name).id for name in joint_names if name.startswith("robot")]
        one_dof = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
        self._indexed = len(ids) > 1 and all(model.jnt_type[i] in one_dof for i in ids)
        self._qpos = model.jnt_qposadr[ids]
        self._qvel = model.jnt_dofadr[ids]

    def __getattr__(self, name: str):
        return getattr(self._stock, name)

    def robot_get_obs(self, model, data, joint_names):
        if not self._indexed or joint_names is not self._names:
            return self._stock.robot_get_obs(model, data, joint_names)
        return data.qpos[self._qpos], data.qvel[self._qvel]  # fancy indexing copies
