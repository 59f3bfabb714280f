"""Visual gridworld of the paper's section III.A.

The agent walks an N x N grid and sees nothing but the image carpeting the cell
under its foot; its position is given in ``info`` only, for evaluation and
baselines. The paper's Fig. 2 sharing conditions, the Fig. 5 history case
(``shared_cells``), the Fig. 6 perturbation (:meth:`VisualGridworldEnv.set_cell_image`)
and the Fig. 7a natural-scene world with transformed views (``image_source="scenes"``)
are all arguments of :class:`VisualGridworldEnv`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sim.image_sources import load_source_images, source_image_count

UP, RIGHT, LEFT, DOWN = 0, 1, 2, 3
_STEPS = {UP: (-1, 0), RIGHT: (0, 1), LEFT: (0, -1), DOWN: (1, 0)}

PAPER_SIZE = 4
PAPER_OBSTACLES = (6, 11)
PAPER_GOAL = 16

_BUMP_REWARD = -1.0
_GOAL_REWARD = 1.0


class VisualGridworldEnv(gym.Env):
    """Navigate an N x N grid of images to the goal cell (paper III.A).

    Cells are numbered ``1..N*N`` row-major from the top-left, so the paper's
    4 x 4 grid (the default) is::

         1  2  3  4
         5  #  7  8        # obstacles 6 and 11
         9 10  # 12        G goal 16
        13 14 15  G

    Every cell, obstacle and goal included, is carpeted with an image; the
    agent stands only on free cells and sees the goal's image on the step that
    reaches it (harmless: the episode ends there).

    Action Space
        ``Discrete(4)`` in the paper's order: 0 up, 1 right, 2 left, 3 down
        (:attr:`ACTION_NAMES`).

    Observation Space
        ``Box(0, 255, (H, W, 3), uint8)``: only the image of the current cell
        (one of its ``n_views`` views). Nothing positional is observed: ``info``
        carries ``cell`` (1-based), ``position`` ((row, col), 0-based) and
        ``view`` for evaluation and baselines only.

    Rewards
        -1 for a move into an obstacle or off the grid (the agent stays put),
        +1 for reaching the goal, 0 otherwise.

    Starting State
        Uniform over the free non-goal cells (:meth:`free_cells`), drawn with
        ``self.np_random``; ``reset(options={"cell": c})`` starts at cell ``c``.

    Episode End
        Terminated when the goal is reached. No truncation inside the env:
        ``SaccadeTree/VisualGridworld-v0`` is registered with
        ``max_episode_steps=100`` (a ``TimeLimit``). Stepping after the end
        raises ``RuntimeError`` until :meth:`reset`.

    Arguments
        size : int, default 4
            Side N of the grid, at least 2.
        obstacles : sequence of int, default (6, 11)
            Obstacle cell numbers.
        goal : int, default 16
            Goal cell number.
        condition : {1, 2, 3, 4}, optional
            One of the paper's Fig. 2 sharing conditions; only on the paper's
            4 x 4 layout. See :func:`paper_condition_groups` for the cells.
        shared_cells : sequence of int, optional
            Cells that all show one image (Fig. 5: ``(2, 5, 12, 15)``); every
            other cell gets its own image.
        cell_images : mapping of int to int, optional
            Explicit image index for every cell ``1..N*N``.
            At most one of ``condition``, ``shared_cells`` and ``cell_images``;
            with none of them every cell has its own image (condition 1).
        image_source : {"objects", "coil", "scenes"}, optional
            ``"objects"`` (default): the project's 100 generated objects,
            128 x 128, view 0 (image index k is object k). ``"coil"``: a local
            COIL-100 folder ``coil_dir``, angle 0 (image index k is ``obj{k+1}``).
            ``"scenes"``: the 16 natural scenes rich in SIFT keypoints
            (:data:`sim.image_sources.N_SOURCE_SCENES`), 640 x 480, with ``n_views``
            random translated, scaled and rotated views per image (paper III.E, Fig. 7a).
            :mod:`sim.image_sources` loads all three.
        images : array-like, optional
            Explicit images instead of a source: ``(n_images, H, W, 3)`` or
            ``(n_images, n_views, H, W, 3)`` uint8 (image index k is
            ``images[k]``). Excludes ``image_source``.
        coil_dir : path, optional
            COIL-100 folder, required by ``image_source="coil"``.
        n_views : int, optional
            Views per image for ``image_source="scenes"`` (default 5, as in
            the paper); each visit shows one of its cell's views, drawn with
            ``self.np_random``.
        image_seed : int, default 0
            Seeds which source images go to which cells and the scene views;
            independent of the episode seed given to :meth:`reset`.
        render_mode : {"rgb_array"}, optional
            ``render()`` then returns the whole grid: cell images tiled,
            obstacles dark, the goal framed in green, the agent in red.

    Notes
    -----
    Image indices are assigned by drawing, with ``np.random.default_rng(image_seed)``,
    distinct source images for the image groups (cells that share an image form
    one group), taken in order of their smallest cell. Cells of a group share the
    very same views, so a shared scene also shares its transformed views.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    ACTION_NAMES = ("up", "right", "left", "down")

    def __init__(
        self,
        size: int = PAPER_SIZE,
        obstacles: Sequence[int] = PAPER_OBSTACLES,
        goal: int = PAPER_GOAL,
        *,
        condition: int | None = None,
        shared_cells: Sequence[int] | None = None,
        cell_images: Mapping[int, int] | None = None,
        image_source: str | None = None,
        images: Any = None,
        coil_dir: str | Path | None = None,
        n_views: int | None = None,
        image_seed: int = 0,
        render_mode: str | None = None,
    ) -> None:
        self.size = _validated_size(size)
        n_cells = self.size * self.size
        self.goal = _validated_cell(goal, n_cells, "goal")
        self.obstacles = _validated_obstacles(obstacles, n_cells, self.goal)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode

        self._distances = self._breadth_first_distances()
        unreachable = [c for c in self.free_cells() if c not in self._distances]
        if unreachable:
            raise ValueError(
                f"free cells {unreachable} cannot reach the goal {self.goal}; "
                "move or remove obstacles so that every free cell has a path to the goal"
            )

        groups = self._image_groups(condition, shared_cells, cell_images)
        views, indices = _group_images(groups, image_source, images, coil_dir, n_views, image_seed)
        # Cells of one group reference the same (n_views, H, W, 3) array.
        self._cell_views: dict[int, np.ndarray] = {}
        self._cell_index: dict[int, int | None] = {}
        for (group, _), group_views, index in zip(groups, views, indices, strict=True):
            for cell in group:
                self._cell_views[cell] = group_views
                self._cell_index[cell] = index
        self.n_views = int(views[0].shape[0])
        self.image_shape = tuple(int(n) for n in views[0].shape[1:])

        self.action_space = spaces.Discrete(4)
        self.observation_space = spaces.Box(0, 255, self.image_shape, dtype=np.uint8)
        self._cell: int | None = None
        self._view = 0
        self._terminated = False

    # ----------------------------------------------------------------- layout

    def free_cells(self) -> list[int]:
        """Non-obstacle, non-goal cells in increasing order (the starting cells)."""
        n_cells = self.size * self.size
        return [c for c in range(1, n_cells + 1) if c != self.goal and c not in self.obstacles]

    def shortest_distances(self) -> dict[int, int]:
        """Steps from each reachable non-obstacle cell to the goal (BFS), goal included as 0."""
        return dict(self._distances)

    def optimal_actions(self, cell: int) -> frozenset[int]:
        """Actions from free non-goal ``cell`` that lie on a shortest path to the goal."""
        self._check_free_cell(cell)
        distance = self._distances[cell]
        return frozenset(
            action
            for action in _STEPS
            if self._distances.get(self._neighbour(cell, action), -1) == distance - 1
        )

    def move(self, cell: int, action: int) -> tuple[int, float, bool]:
        """Pure transition from free non-goal ``cell``: ``(next_cell, reward, terminated)``.

        A move off the grid or into an obstacle returns ``(cell, -1.0, False)``;
        reaching the goal returns ``(goal, 1.0, True)``; any other move ``(next, 0.0, False)``.
        """
        self._check_free_cell(cell)
        if not self.action_space.contains(action):
            raise ValueError(
                f"action must be an int in 0..3 (up, right, left, down), got {action!r}"
            )
        target = self._neighbour(cell, int(action))
        if target is None or target in self.obstacles:
            return cell, _BUMP_REWARD, False
        if target == self.goal:
            return target, _GOAL_REWARD, True
        return target, 0.0, False

    def _neighbour(self, cell: int, action: int) -> int | None:
        """Cell one step from ``cell`` in direction ``action``, None when off the grid."""
        row, col = divmod(cell - 1, self.size)
        step_row, step_col = _STEPS[action]
        row, col = row + step_row, col + step_col
        if not (0 <= row < self.size and 0 <= col < self.size):
            return None
        return row * self.size + col + 1

    def _breadth_first_distances(self) -> dict[int, int]:
        # Moves are reversible on a grid, so BFS outward from the goal gives
        # every cell's distance to it.
        distances = {self.goal: 0}
        frontier = deque([self.goal])
        while frontier:
            cell = frontier.popleft()
            for action in _STEPS:
                neighbour = self._neighbour(cell, action)
                if (
                    neighbour is not None
                    and neighbour not in self.obstacles
                    and neighbour not in distances
                ):
                    distances[neighbour] = distances[cell] + 1
                    frontier.append(neighbour)
        return distances

    def _check_free_cell(self, cell: Any) -> None:
        if cell not in self.free_cells():
            raise ValueError(f"cell must be a free non-goal cell {self.free_cells()}, got {cell!r}")

    # ----------------------------------------------------------------- images

    def _image_groups(
        self,
        condition: int | None,
        shared_cells: Sequence[int] | None,
        cell_images: Mapping[int, int] | None,
    ) -> list[tuple[tuple[int, ...], int | None]]:
        """Cells grouped by shared image, with the group's image index when ``cell_images`` fixes it.

        Each group is sorted and the groups are ordered by their smallest cell.
        """
        given = [
            name
            for name, value in (
                ("condition", condition),
                ("shared_cells", shared_cells),
                ("cell_images", cell_images),
            )
            if value is not None
        ]
        if len(given) > 1:
            raise ValueError(
                f"give at most one of condition, shared_cells, cell_images; got {given}"
            )
        n_cells = self.size * self.size
        if cell_images is not None:
            return _groups_from_mapping(cell_images, n_cells)
        if condition is not None:
            sharing = paper_condition_groups(self, condition)
        elif shared_cells is not None:
            sharing = [self._validated_shared_cells(shared_cells)]
        else:
            sharing = []
        shared = {cell for group in sharing for cell in group}
        groups = [tuple(group) for group in sharing]
        groups += [(cell,) for cell in range(1, n_cells + 1) if cell not in shared]
        return [(group, None) for group in sorted(groups)]

    def _validated_shared_cells(self, shared_cells: Sequence[int]) -> tuple[int, ...]:
        n_cells = self.size * self.size
        cells = [_validated_cell(c, n_cells, "shared_cells entry") for c in shared_cells]
        if len(set(cells)) != len(cells):
            raise ValueError(f"shared_cells has duplicate cells: {list(shared_cells)!r}")
        if len(cells) < 2:
            raise ValueError(
                f"shared_cells needs at least 2 cells to share, got {list(shared_cells)!r}"
            )
        on_obstacles = sorted(set(cells) & set(self.obstacles))
        if on_obstacles:
            raise ValueError(
                f"shared_cells includes obstacle cells {on_obstacles}; the agent never stands "
                "there, so share only free or goal cells"
            )
        return tuple(sorted(cells))

    @property
    def cell_to_image_index(self) -> dict[int, int | None]:
        """Source image index shown by each cell; None once replaced by :meth:`set_cell_image`."""
        return dict(self._cell_index)

    def cell_image(self, cell: int, view: int = 0) -> np.ndarray:
        """A copy of ``view`` of the image carpeting ``cell`` (any cell, obstacles included)."""
        cell_views = self._cell_views.get(cell)
        if cell_views is None:
            raise ValueError(f"cell must be in 1..{self.size * self.size}, got {cell!r}")
        if not (isinstance(view, int | np.integer) and 0 <= view < self.n_views):
            raise ValueError(f"view must be an int in 0..{self.n_views - 1}, got {view!r}")
        return cell_views[view].copy()

    def set_cell_image(self, cell: int, image: Any) -> None:
        """Carpet ``cell`` alone with a new image (paper III.D, Fig. 6 perturbation).

        ``image`` is one ``(H, W, 3)`` uint8 image, shown for every view, or
        ``(n_views, H, W, 3)``. Cells that shared the old image keep it.
        """
        if cell not in self._cell_views:
            raise ValueError(f"cell must be in 1..{self.size * self.size}, got {cell!r}")
        array = np.asarray(image)
        if array.shape == self.image_shape:
            array = np.repeat(array[np.newaxis], self.n_views, axis=0)
        if array.shape != (self.n_views, *self.image_shape) or array.dtype != np.uint8:
            raise ValueError(
                f"image must be uint8 of shape {self.image_shape} or "
                f"{(self.n_views, *self.image_shape)}, got {array.dtype} {array.shape}"
            )
        self._cell_views[cell] = array.copy()
        self._cell_index[cell] = None

    # ------------------------------------------------------------ gym API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode at a uniform free non-goal cell, or at ``options["cell"]``."""
        super().reset(seed=seed)
        options = options or {}
        if "cell" in options:
            self._check_free_cell(options["cell"])
            self._cell = int(options["cell"])
        else:
            free = self.free_cells()
            self._cell = free[int(self.np_random.integers(len(free)))]
        self._terminated = False
        return self._observe(), self._info()

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Move one cell (paper III.A rewards); see the class docstring."""
        if self._cell is None or self._terminated:
            raise RuntimeError(
                "call reset() before step(): the episode has not started or has ended"
            )
        self._cell, reward, self._terminated = self.move(self._cell, action)
        return self._observe(), reward, self._terminated, False, self._info()

    def _observe(self) -> np.ndarray:
        self._view = int(self.np_random.integers(self.n_views))
        return self._cell_views[self._cell][self._view].copy()

    def _info(self) -> dict[str, Any]:
        return {
            "cell": self._cell,
            "position": divmod(self._cell - 1, self.size),
            "view": self._view,
        }

    def render(self) -> np.ndarray | None:
        """The whole grid as an RGB array when ``render_mode="rgb_array"``, else None."""
        if self.render_mode != "rgb_array":
            return None
        height, width = self.image_shape[:2]
        scale = min(1.0, 128 / width)
        tile_width, tile_height = max(1, round(width * scale)), max(1, round(height * scale))
        border = 2
        canvas = np.full(
            (
                self.size * tile_height + (self.size + 1) * border,
                self.size * tile_width + (self.size + 1) * border,
                3,
            ),
            255,
            dtype=np.uint8,
        )
        for cell in range(1, self.size * self.size + 1):
            row, col = divmod(cell - 1, self.size)
            top = border + row * (tile_height + border)
            left = border + col * (tile_width + border)
            view = self._view if cell == self._cell else 0
            tile = cv2.resize(
                self._cell_views[cell][view],
                (tile_width, tile_height),
                interpolation=cv2.INTER_AREA,
            )
            canvas[top : top + tile_height, left : left + tile_width] = (
                tile // 5 if cell in self.obstacles else tile
            )
            corner = (left, top)
            far_corner = (left + tile_width - 1, top + tile_height - 1)
            if cell in self.obstacles:
                cv2.line(canvas, corner, far_corner, (110, 110, 110), 2)
                cv2.line(canvas, (left, far_corner[1]), (far_corner[0], top), (110, 110, 110), 2)
            if cell == self.goal:
                cv2.rectangle(canvas, corner, far_corner, (0, 200, 0), 4)
            if cell == self._cell:
                cv2.rectangle(canvas, corner, far_corner, (230, 0, 0), 3)
            cv2.putText(
                canvas,
                str(cell),
                (left + 4, top + 14),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.4,
                (255, 255, 0),
                1,
                cv2.LINE_AA,
            )
        return canvas


def paper_condition_groups(env: VisualGridworldEnv, condition: int) -> list[tuple[int, ...]]:
    """Cells sharing one image under the paper's Fig. 2 ``condition`` (1-4).

    Only the paper's 4 x 4 layout (obstacles 6 and 11, goal 16) is defined. Its
    13 free non-goal cells have the BFS-optimal actions right only (2, 7, 13,
    14, 15), down only (4, 5, 8, 10, 12) or both (1, 3, 9). The paper does not
    say which cells it grouped, so the choice here is:

    - the *right group* is the right-only cells plus, in cell order, the cells
      with both actions until it has 7 cells (1, 2, 3, 7, 13, 14, 15); the
      *down group* is the other 6 (4, 5, 8, 9, 10, 12);
    - condition 1: no sharing (13 distinct images on the free non-goal cells);
    - condition 2: the 3 last right-only cells, the bottom row 13, 14, 15
      (11 distinct images, the "11 objects" of Fig. 1);
    - condition 3: the right group (7 distinct images);
    - condition 4: the right group and the down group (2 distinct images).

    Every group's cells have the shared action among their optimal actions, so
    each condition is solvable without history.
    """
    if condition not in (1, 2, 3, 4):
        raise ValueError(f"condition must be 1, 2, 3 or 4 (paper Fig. 2), got {condition!r}")
    if (env.size, env.obstacles, env.goal) != (PAPER_SIZE, PAPER_OBSTACLES, PAPER_GOAL):
        raise ValueError(
            f"condition applies only to the paper's 4x4 grid with obstacles {PAPER_OBSTACLES} "
            f"and goal {PAPER_GOAL}, got size {env.size}, obstacles {env.obstacles}, "
            f"goal {env.goal}; use shared_cells or cell_images for other grids"
        )
    optimal = {cell: env.optimal_actions(cell) for cell in env.free_cells()}
    right_only = [c for c, actions in optimal.items() if actions == {RIGHT}]
    down_only = [c for c, actions in optimal.items() if actions == {DOWN}]
    both = [c for c, actions in optimal.items() if actions == {RIGHT, DOWN}]
    assert len(right_only) + len(down_only) + len(both) == 13, optimal
    n_fill = 7 - len(right_only)
    right_group = tuple(sorted(right_only + both[:n_fill]))
    down_group = tuple(sorted(down_only + both[n_fill:]))
    return {
        1: [],
        2: [tuple(right_only[-3:])],
        3: [right_group],
        4: [right_group, down_group],
    }[condition]


def _validated_size(size: Any) -> int:
    if not isinstance(size, int | np.integer) or isinstance(size, bool) or size < 2:
        raise ValueError(f"size must be an int of at least 2, got {size!r}")
    return int(size)


def _validated_cell(cell: Any, n_cells: int, name: str) -> int:
    if not isinstance(cell, int | np.integer) or isinstance(cell, bool) or not 1 <= cell <= n_cells:
        raise ValueError(f"{name} must be a cell number in 1..{n_cells}, got {cell!r}")
    return int(cell)


def _validated_obstacles(obstacles: Sequence[int], n_cells: int, goal: int) -> tuple[int, ...]:
    cells = [_validated_cell(c, n_cells, "obstacle") for c in obstacles]
    duplicates = sorted({c for c in cells if cells.count(c) > 1})
    if duplicates:
        raise ValueError(f"obstacles has duplicate cells {duplicates}: {list(obstacles)!r}")
    if goal in cells:
        raise ValueError(f"obstacle {goal} is on the goal cell; move the goal or the obstacle")
    return tuple(sorted(cells))


def _groups_from_mapping(
    cell_images: Mapping[int, int], n_cells: int
) -> list[tuple[tuple[int, ...], int | None]]:
    cells = {_validated_cell(c, n_cells, "cell_images key") for c in cell_images}
    missing = sorted(set(range(1, n_cells + 1)) - cells)
    if missing:
        raise ValueError(f"cell_images must give an image index for every cell; missing {missing}")
    by_index: dict[int, list[int]] = {}
    for cell, index in cell_images.items():
        if not isinstance(index, int | np.integer) or isinstance(index, bool) or index < 0:
            raise ValueError(f"cell_images[{cell}] must be a non-negative int, got {index!r}")
        by_index.setdefault(int(index), []).append(int(cell))
    return sorted((tuple(sorted(cells)), index) for index, cells in by_index.items())


def _group_images(
    groups: list[tuple[tuple[int, ...], int | None]],
    image_source: str | None,
    images: Any,
    coil_dir: str | Path | None,
    n_views: int | None,
    image_seed: int,
) -> tuple[list[np.ndarray], list[int]]:
    """Views ``(n_views, H, W, 3)`` and source image index of every group."""
    if images is not None:
        if image_source is not None:
            raise ValueError(
                f"give images or image_source, not both (image_source={image_source!r})"
            )
        if n_views is not None:
            raise ValueError(
                f"n_views={n_views!r} comes from the images array; give images of shape "
                "(n_images, n_views, H, W, 3) instead"
            )
        library = _validated_images(images)
        n_available = library.shape[0]
    else:
        image_source = "objects" if image_source is None else image_source
        n_available = source_image_count(image_source, coil_dir)
    if groups[0][1] is None:
        if len(groups) > n_available:
            raise ValueError(
                f"the grid needs {len(groups)} distinct images but the source has {n_available}; "
                "share more cells (shared_cells, condition) or give more images"
            )
        rng = np.random.default_rng(image_seed)
        indices = [int(i) for i in rng.choice(n_available, size=len(groups), replace=False)]
    else:
        indices = [index for _, index in groups]
        too_large = sorted(i for i in indices if i >= n_available)
        if too_large:
            raise ValueError(
                f"cell_images uses image indices {too_large} but the source has only "
                f"{n_available} images (indices 0..{n_available - 1})"
            )
    if images is not None:
        return [library[i].copy() for i in indices], indices
    loaded = load_source_images(
        image_source, indices, coil_dir=coil_dir, n_views=n_views, image_seed=image_seed
    )
    return list(loaded), indices


def _validated_images(images: Any) -> np.ndarray:
    array = np.asarray(images)
    if array.ndim == 4:
        array = array[:, np.newaxis]
    if array.ndim != 5 or array.shape[-1] != 3 or array.dtype != np.uint8 or array.shape[0] == 0:
        raise ValueError(
            "images must be uint8 RGB of shape (n_images, H, W, 3) or "
            f"(n_images, n_views, H, W, 3), got {array.dtype} {array.shape}"
        )
    return array
