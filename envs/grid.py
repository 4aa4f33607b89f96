"""Grid tasks: reach a goal cell in an empty room, on minigrid's grid, walls and renderer.

Conventions (minigrid's frame):
- `size` counts the walkable cells per side; the minigrid grid is (size + 2) x (size + 2) with
  the surrounding walls at x, y in {0, size + 1}. So GridEmpty25 has 25 x 25 free cells.
- a cell is (x, y) with x growing rightwards and y growing downwards; free cells have x, y in
  [1, size]. Observations and goals are these raw integer cell coordinates as float64.
- actions: 0 up (y - 1), 1 down (y + 1), 2 left (x - 1), 3 right (x + 1), 4 stay.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from minigrid.core.grid import Grid
from minigrid.core.world_object import Goal

from gcrl_bench.envs.spec import check_image_size

ACTION_NAMES = ("up", "down", "left", "right", "stay")
UP, DOWN, LEFT, RIGHT, STAY = range(len(ACTION_NAMES))
# (dx, dy) per action, and the minigrid agent_dir (0 right, 1 down, 2 left, 3 up) it turns to.
MOVES: tuple[tuple[int, int], ...] = ((0, -1), (0, 1), (-1, 0), (1, 0), (0, 0))
_HEADINGS: tuple[int | None, ...] = (3, 1, 2, 0, None)  # stay keeps the heading


class GridGoalEnv(gym.Env):
    """Empty room of `size` x `size` free cells; the agent walks to a goal cell.

    Start and goal are distinct free cells drawn uniformly. Reward is 0 on the goal cell and -1
    elsewhere; the episode never terminates and is truncated after 3 * size steps.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, size: int, render_mode: str | None = None, tile_size: int = 16):
        if size < 2:
            raise ValueError(f"size counts the free cells per side and must be >= 2, got {size}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        check_image_size(f"GridEmpty{size}", tile_size=tile_size)
        self.size = size
        self.render_mode = render_mode
        self.tile_size = tile_size
        self.horizon = 3 * size

        self.grid = Grid(size + 2, size + 2)
        self.grid.wall_rect(0, 0, size + 2, size + 2)
        # Read the free cells off the grid once, before any goal is placed, so that reset only
        # draws indices and step only looks up the one cell it moves into.
        self._free_cells = [
            (x, y)
            for y in range(self.grid.height)
            for x in range(self.grid.width)
            if self.grid.get(x, y) is None
        ]
        self._goal_obj = Goal()

        cell = spaces.Box(low=1.0, high=float(size), shape=(2,), dtype=np.float64)
        self.observation_space = spaces.Dict(
            {"observation": cell, "achieved_goal": cell, "desired_goal": cell}
        )
        self.action_space = spaces.Discrete(5)

        self.agent_pos = self._free_cells[0]
        self.goal_pos = self._free_cells[-1]
        self.agent_dir = 0  # only drawn: the triangle points where the agent last moved
        self._steps = 0

    # -- episode -------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        n = len(self._free_cells)
        # Uniform over ordered pairs of distinct cells: the goal skips the start's index.
        start = int(self.np_random.integers(n))
        goal = int(self.np_random.integers(n - 1))
        goal += goal >= start
        self.grid.set(*self.goal_pos, None)
        self.agent_pos, self.goal_pos = self._free_cells[start], self._free_cells[goal]
        self.grid.set(*self.goal_pos, self._goal_obj)
        self.agent_dir = 0
        self._steps = 0
        return self._obs(), {"is_success": 0.0}

    def step(self, action: int):
        dx, dy = MOVES[action]
        target = (self.agent_pos[0] + dx, self.agent_pos[1] + dy)
        cell = self.grid.get(*target)
        if cell is None or cell.can_overlap():  # walls block: the agent stays
            self.agent_pos = target
        if _HEADINGS[action] is not None:
            self.agent_dir = _HEADINGS[action]
        self._steps += 1
        success = float(self.agent_pos == self.goal_pos)
        truncated = self._steps >= self.horizon
        return self._obs(), success - 1.0, False, truncated, {"is_success": success}

    def _obs(self) -> dict[str, np.ndarray]:
        # Fresh arrays each step: replay buffers may keep references to them.
        agent = np.array(self.agent_pos, dtype=np.float64)
        return {
            "observation": agent,
            "achieved_goal": agent.copy(),
            "desired_goal": np.array(self.goal_pos, dtype=np.float64),
        }

    # -- rewards -------------------------------------------------------------------------------
    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> np.ndarray:
        """Sparse reward in {-1, 0}, float32, over any leading batch shape [..., 2].

        Same cell means every coordinate within half a cell, so float32 round trips still count.
        """
        gap = np.abs(np.asarray(achieved_goal, np.float64) - np.asarray(desired_goal, np.float64))
        return np.where(np.max(gap, axis=-1) < 0.5, 0.0, -1.0).astype(np.float32)

    # -- rendering -----------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """An RGB image [H, W, 3] uint8 of walls, goal and agent, from minigrid's renderer."""
        if self.render_mode != "rgb_array":
            return None
        return self.grid.render(self.tile_size, self.agent_pos, self.agent_dir)
