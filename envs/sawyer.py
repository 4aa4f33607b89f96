"""Sawyer tasks of multiworld, rebuilt on metaworld's Sawyer MuJoCo model and mocap control.

The arm is driven as in multiworld and metaworld: each step moves the target of a mocap body
welded to the hand by 0.02 * clip(a, -1, 1), clipped to the hand's box, then runs 40 steps of
metaworld's 2.5 ms timestep (0.1 s per env step) with the gripper held closed. The end effector
is metaworld's `hand` body. The arm links get MuJoCo gravity compensation, as the real Sawyer's
controller does: without it the soft weld sags 4 mm under the arm's weight. With it the hand
rests on its target, so at rest the new target is also hand + 0.02 * a. The target, not the
measured hand, carries over between steps: re-anchoring on the lagging hand would make the hand
creep sideways (1 cm over 25 steps of pushing) and slow down under load.

Frame mapping (multiworld -> metaworld), measured on metaworld's model. Metaworld's arm, base and
mocap defaults come from multiworld (its default hand box is multiworld's reach box, its puck
starts at the same (0, 0.6)), so x and y are unchanged. The table surface is at z = 0 and the
fingertips are 0.045 below the `hand` body, so z is placed by what each range means on the table:
- SawyerReachXYZ: unchanged, hand box and goals (-0.2, 0.55, 0.05) to (0.2, 0.75, 0.3). At
  z = 0.05 the fingertips are 5 mm above the table (metaworld's own hand_low z is 0.05); the hand
  comes to rest within 0.1 mm of every corner of the box.
- SawyerPushAndReachEasy: the push height, multiworld's z = 0.02, becomes hand z = 0.055, which
  puts the fingertips 1 cm above the table and across the lower 3 cm of the 4 cm tall puck
  (metaworld's push puck: radius 0.02, resting at z = 0.02). Multiworld's start height 0.07 gets
  the same +0.035 shift: the hand starts at (0, 0.4, 0.105) and is lowered to 0.055 before the
  episode begins. Hand box (-0.15, 0.4, 0.055) to (0.15, 0.7, 0.055); puck box, start and goals
  in x, y unchanged.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from gcrl_bench.envs.spec import check_image_size

# Found without importing metaworld: its package import builds every benchmark env class.
_ASSETS = Path(importlib.util.find_spec("metaworld").origin).parent / "assets" / "sawyer_xyz"

ACTION_SCALE = 0.02  # metres of mocap target per unit action and step
STEP_SECONDS = 0.1  # simulated time per env step
SUCCESS_DISTANCE = 0.06
_GRIPPER_CLOSED = np.array([1.0, -1.0])  # position targets of r_close, l_close (clipped to range)
_MOCAP_QUAT = np.array([1.0, 0.0, 1.0, 0.0])  # gripper pointing down, as in metaworld
_SETTLE_STEPS = 800  # simulation steps (2 s) to bring the arm to rest at a mocap target


def _goal_space(low: np.ndarray, high: np.ndarray) -> spaces.Dict:
    """Goals lie in [low, high]; the state may overshoot it by the few mm the weld lets the hand
    trail its target (at most 6 mm measured), so its bounds get a margin of 0.02."""
    state = spaces.Box(low - 0.02, high + 0.02, dtype=np.float64)
    goal = spaces.Box(low, high, dtype=np.float64)
    return spaces.Dict({"observation": state, "achieved_goal": state, "desired_goal": goal})


def _table_view() -> mujoco.MjvCamera:
    camera = mujoco.MjvCamera()
    camera.lookat[:] = (0.0, 0.6, 0.05)
    camera.azimuth, camera.elevation, camera.distance = 225.0, -35.0, 1.1
    return camera


class _SawyerMocapEnv(gym.Env):
    """Shared mocap arm: model loading, the settled start state, stepping and rendering."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": int(1 / STEP_SECONDS)}

    def __init__(
        self,
        spec: mujoco.MjSpec,
        hand_low: np.ndarray,
        hand_high: np.ndarray,
        render_mode: str | None,
        width: int,
        height: int,
        camera: str | None,
    ):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        task = type(self).__name__
        check_image_size(task, width=width, height=height)
        for body in spec.body("right_arm_base_link").find_all(mujoco.mjtObj.mjOBJ_BODY):
            body.gravcomp = 1.0
        # the offscreen buffer bounds the image size (640 x 480 in the model's file)
        spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, width)
        spec.visual.global_.offheight = max(spec.visual.global_.offheight, height)
        self.model = spec.compile()
        cameras = [self.model.camera(i).name for i in range(self.model.ncam)]
        if camera is not None and camera not in cameras:
            raise ValueError(f"{task}: camera {camera!r} is not one of {', '.join(cameras)}")
        self.data = mujoco.MjData(self.model)
        # Metaworld's weld: mocap and hand coincide, with the gripper pointing down.
        self.model.eq_data[0] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 5.0]
        self.frame_skip = round(STEP_SECONDS / self.model.opt.timestep)
        self.hand_low, self.hand_high = hand_low, hand_high
        self._hand_body = self.model.body("hand").id
        self.render_mode, self.width, self.height, self.camera = render_mode, width, height, camera
        self._renderer: mujoco.Renderer | None = None

    def _settle(self, *mocap_targets: np.ndarray) -> np.ndarray:
        """Moves the hand through the targets to rest there; returns qpos, the start state."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.ctrl[:] = _GRIPPER_CLOSED
        self.data.mocap_quat[0] = _MOCAP_QUAT
        for target in mocap_targets:
            self.data.mocap_pos[0] = target
            mujoco.mj_step(self.model, self.data, nstep=_SETTLE_STEPS)
        return self.data.qpos.copy()

    def _restore(self, qpos: np.ndarray, mocap_pos: np.ndarray) -> None:
        # mj_resetData also clears the solver's warm start, so an episode never depends on the
        # one before it.
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = qpos
        self.data.ctrl[:] = _GRIPPER_CLOSED
        self.data.mocap_pos[0] = mocap_pos
        self.data.mocap_quat[0] = _MOCAP_QUAT
        mujoco.mj_forward(self.model, self.data)

    @property
    def _hand(self) -> np.ndarray:
        """The hand's position, read from data each time (a view kept once would go stale in a
        copy of the env, whose data is another array)."""
        return self.data.xpos[self._hand_body]

    def _move_hand(self, delta: np.ndarray) -> None:
        """One env step: mocap target += delta inside the hand's box, then 0.1 s of physics."""
        target = self.data.mocap_pos[0]
        np.clip(target + delta, self.hand_low, self.hand_high, out=target)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        self._after_physics()
        # Positions as of the final state; mj_step leaves them one substep behind.
        mujoco.mj_kinematics(self.model, self.data)

    # -- what each task defines -----------------------------------------------------------------
    def _hand_delta(self, action: np.ndarray) -> np.ndarray:
        """The move [3] of the mocap target for an action already clipped to [-1, 1]."""
        raise NotImplementedError

    def _after_physics(self) -> None:
        """Runs between the physics and the observation (the puck clamp)."""

    def _obs(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """Boolean success over any leading batch shape [..., goal_dim] -> [...]."""
        raise NotImplementedError

    def _info(self, achieved_goal: np.ndarray) -> dict[str, float]:
        raise NotImplementedError

    # -- episode -------------------------------------------------------------------------------
    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        self._move_hand(self._hand_delta(np.clip(np.asarray(action, np.float64), -1.0, 1.0)))
        obs = self._obs()
        info = self._info(obs["achieved_goal"])
        return obs, info["is_success"] - 1.0, False, False, info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> np.ndarray:
        """Sparse reward in {-1, 0}, float32, over any leading batch shape [..., goal_dim]."""
        achieved_goal = np.asarray(achieved_goal, np.float64)
        desired_goal = np.asarray(desired_goal, np.float64)
        return np.where(self._success(achieved_goal, desired_goal), 0.0, -1.0).astype(np.float32)

    def render(self) -> np.ndarray | None:
        """An RGB image [height, width, 3] uint8, from the model's camera named `camera` if given
        (metaworld's corner cameras show the scene upside down), else from over the table's corner.
        Headless machines need MUJOCO_GL=egl (or osmesa) set before mujoco is imported.
        """
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        self._renderer.update_scene(self.data, camera=self.camera or _table_view())
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class SawyerReachXYZ(_SawyerMocapEnv):
    """Move the end effector to a 3D goal; success when it is within 0.06 of it.

    obs = achieved goal = hand xyz; goals uniform in the hand's box; 3-d actions in [-1, 1].
    """

    HAND_LOW = np.array([-0.2, 0.55, 0.05])
    HAND_HIGH = np.array([0.2, 0.75, 0.3])
    HAND_START = np.array([0.0, 0.6, 0.2])  # metaworld's and multiworld's reach start

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str | None = None,
    ):
        spec = mujoco.MjSpec.from_file(str(_ASSETS / "sawyer_reach_v3.xml"))
        spec.detach_body(spec.body("obj"))  # the reach scene's puck only costs contacts here
        super().__init__(spec, self.HAND_LOW, self.HAND_HIGH, render_mode, width, height, camera)
        self._start_qpos = self._settle(self.HAND_START)
        self._goal_marker = self.model.site("goal").id

        self.observation_space = _goal_space(self.HAND_LOW, self.HAND_HIGH)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.goal = self.HAND_START.copy()

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, float]]:
        super().reset(seed=seed)
        self.goal = self.np_random.uniform(self.HAND_LOW, self.HAND_HIGH)
        self.model.site_pos[self._goal_marker] = self.goal  # drawn only
        self._restore(self._start_qpos, self.HAND_START)
        obs = self._obs()
        return obs, self._info(obs["achieved_goal"])

    def _hand_delta(self, action: np.ndarray) -> np.ndarray:
        return ACTION_SCALE * action

    def _obs(self) -> dict[str, np.ndarray]:
        # Fresh arrays each step: replay buffers may keep references to them.
        hand = self._hand.copy()
        return {"observation": hand, "achieved_goal": hand.copy(), "desired_goal": self.goal.copy()}

    def _success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return np.linalg.norm(achieved_goal - desired_goal, axis=-1) < SUCCESS_DISTANCE

    def _info(self, achieved_goal: np.ndarray) -> dict[str, float]:
        return {
            "is_success": float(self._success(achieved_goal, self.goal)),
            "hand_distance": float(np.linalg.norm(achieved_goal - self.goal)),
        }


class SawyerPushAndReachEasy(_SawyerMocapEnv):
    """Push the puck to its goal and bring the hand to another; success when both are within 0.06.

    obs = achieved goal = [hand x, y, z, puck x, y]; 2-d actions move the hand in x, y at the fixed
    push height. `hand_only_reward=True` rewards (and scores) the hand alone, the original study's
    quirk.
    """

    PUSH_Z = 0.055  # multiworld's 0.02: fingertips 1 cm above the table, across the puck
    HAND_LOW = np.array([-0.15, 0.4, PUSH_Z])
    HAND_HIGH = np.array([0.15, 0.7, PUSH_Z])
    HAND_START = np.array([0.0, 0.4, PUSH_Z + 0.05])  # multiworld's (0, 0.4, 0.07)
    HAND_LOWERED = np.array([0.0, 0.4, PUSH_Z])  # where episodes begin
    PUCK_LOW = np.array([-0.1, 0.45])
    PUCK_HIGH = np.array([0.1, 0.65])
    PUCK_START = np.array([0.0, 0.6])
    GOAL_LOW = np.concatenate([HAND_LOW, PUCK_LOW])
    GOAL_HIGH = np.concatenate([HAND_HIGH, PUCK_HIGH])
    MIN_GOAL_SEPARATION = 0.07  # hand goal and puck goal farther apart than this in x, y

    def __init__(
        self,
        hand_only_reward: bool = False,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str | None = None,
    ):
        spec = mujoco.MjSpec.from_file(str(_ASSETS / "sawyer_push_v3.xml"))
        spec.worldbody.add_site(
            name="hand_goal",
            size=[0.02, 0.02, 0.02],
            rgba=[0.8, 0.0, 0.0, 1.0],
            pos=self.HAND_START,
        )
        if not isinstance(hand_only_reward, bool):  # "False", a str from a config, is truthy
            raise ValueError(
                "SawyerPushAndReachEasy: hand_only_reward is True or False, "
                f"got {hand_only_reward!r}"
            )
        super().__init__(spec, self.HAND_LOW, self.HAND_HIGH, render_mode, width, height, camera)
        self.hand_only_reward = hand_only_reward

        puck = self.model.joint("objjoint")  # free joint: qpos xyz + quaternion, qvel 6-d
        self._puck_pose = slice(puck.qposadr[0], puck.qposadr[0] + 7)
        self._puck_xy = slice(puck.qposadr[0], puck.qposadr[0] + 2)
        self._puck_velocity = slice(puck.dofadr[0], puck.dofadr[0] + 6)
        # Start state: hand at its start height, lowered to the push height, puck at rest.
        self._start_qpos = self._settle(self.HAND_START, self.HAND_LOWERED)
        self._start_qpos[self._puck_xy] = self.PUCK_START
        self._puck_rest = self._start_qpos[self._puck_pose].copy()  # upright, on the table
        self._goal_markers = (self.model.site("hand_goal").id, self.model.site("goal").id)

        self.observation_space = _goal_space(self.GOAL_LOW, self.GOAL_HIGH)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.goal = np.concatenate([self.HAND_START, self.PUCK_START])
        self._delta = np.zeros(3)

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, float]]:
        super().reset(seed=seed)
        self.goal = self._sample_goal()
        hand_marker, puck_marker = self._goal_markers  # drawn only
        self.model.site_pos[hand_marker] = self.goal[:3]
        self.model.site_pos[puck_marker, :2] = self.goal[3:]
        self._restore(self._start_qpos, self.HAND_LOWERED)
        obs = self._obs()
        return obs, self._info(obs["achieved_goal"])

    def _sample_goal(self) -> np.ndarray:
        while True:
            goal = self.np_random.uniform(self.GOAL_LOW, self.GOAL_HIGH)
            if np.linalg.norm(goal[:2] - goal[3:]) > self.MIN_GOAL_SEPARATION:
                return goal

    def _hand_delta(self, action: np.ndarray) -> np.ndarray:
        # z gets no delta: the box's z range is the push height alone.
        self._delta[:2] = ACTION_SCALE * action
        return self._delta

    def _after_physics(self) -> None:
        # Multiworld's clamp_puck_on_step: a puck pushed out of its box is put back on the edge,
        # upright and at rest.
        puck_xy = self.data.qpos[self._puck_xy]
        inside = np.clip(puck_xy, self.PUCK_LOW, self.PUCK_HIGH)
        if not np.array_equal(inside, puck_xy):
            self.data.qpos[self._puck_pose] = self._puck_rest
            self.data.qpos[self._puck_xy] = inside
            self.data.qvel[self._puck_velocity] = 0.0

    def _obs(self) -> dict[str, np.ndarray]:
        state = np.concatenate([self._hand, self.data.qpos[self._puck_xy]])  # a fresh array
        return {
            "observation": state,
            "achieved_goal": state.copy(),
            "desired_goal": self.goal.copy(),
        }

    def _success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        gap = achieved_goal - desired_goal  # [..., 5]: hand xyz, puck xy
        success = np.linalg.norm(gap[..., :3], axis=-1) < SUCCESS_DISTANCE
        if not self.hand_only_reward:
            success &= np.linalg.norm(gap[..., 3:], axis=-1) < SUCCESS_DISTANCE
        return success

    def _info(self, achieved_goal: np.ndarray) -> dict[str, float]:
        return {
            "is_success": float(self._success(achieved_goal, self.goal)),
            "hand_distance": float(np.linalg.norm(achieved_goal[:3] - self.goal[:3])),
            "puck_distance": float(np.linalg.norm(achieved_goal[3:] - self.goal[3:])),
        }
