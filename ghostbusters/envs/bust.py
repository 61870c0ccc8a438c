"""``ghostbusters/Bust-v0``: the lecture's sensing game (bust mode) as a Gymnasium environment.

The rules are :class:`BustGame`'s (``ghostbusters play --mode bust``): the ghosts start
anywhere and move once per time step; an action probes a cell (a time step, then one colour
reading per living ghost taken there; -1 point), busts a cell (a ghost there is caught, a
miss costs 10) or waits (a time step, free). ``reset(seed=s)`` is the game of ``play --mode bust
--seed s``.

- Actions: ``Discrete(1 + 2n)`` -- ``0`` wait, ``1 + c`` probe cell ``c``, ``1 + n + c`` bust
  cell ``c`` (cells are the board's flat indices; ``board.cell(c)`` is its ``(x, y)``).
- Observation: ``readings`` (``MultiDiscrete([R + 1] * G)``, ``R`` where there is no reading:
  the step was no probe, or the ghost is busted), ``probe`` (the probed ``(x, y)``, ``(W, H)``
  when the step was no probe) and ``busted`` (``MultiBinary(G)``).
- Reward: the change of the score; terminated when every ghost is busted; truncated after
  ``max_moves`` actions.
"""

from __future__ import annotations

import dataclasses
from typing import Any, cast

import numpy as np

from ghostbusters.envs.hunt import (
    MAX_MOVES,
    gym,
    make_world,
    next_game_seed,
    render_pixels,
    spaces,
)
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.bust import BustGame
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.sensors import make_sensor


class BustEnv(gym.Env):
    """Bust mode (see the module docstring).

    Parameters
    ----------
    layout, ghosts, sensor, num_ghosts : the world, as ``play --mode bust`` takes it (``room``,
        one clockwise ghost, the colour sensor by default; a sensor without colours is
        replaced by the colour sensor, as ``play`` does).
    inference : the module that tracks the ghosts for the rendered board.
    max_moves : actions before the game is truncated.
    render_mode : ``"human"``, ``"rgb_array"`` or ``"ansi"``.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array", "ansi"], "render_fps": 4}

    def __init__(self, layout: str = "room", ghosts: str = "clockwise", sensor: str = "colour",
                 num_ghosts: int | None = 1, inference: str = "exact",
                 max_moves: int = MAX_MOVES, render_mode: str | None = None,
                 cell_size: int = 32) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise GhostbustersError(
                f"render_mode {render_mode!r}: choose from {', '.join(self.metadata['render_modes'])}"
            )
        world = make_world(layout, ghosts, sensor, num_ghosts, max_moves)
        if not world.sensor.labels:  # a probe reads colours
            world = dataclasses.replace(world, sensor=make_sensor("colour"))
        self.world = world
        self.board, self.ghost_models, self.sensor = world.board, world.ghost_models, world.sensor
        make_inference(inference)  # a bad spec fails here
        self.inference = inference
        self.num_ghosts = len(self.ghost_models)
        self.max_moves = world.max_moves
        self.render_mode = render_mode
        self.cell_size = int(cell_size)
        board, g = self.board, self.num_ghosts
        self.no_reading = len(cast(tuple, self.sensor.labels))  # a colour sensor: labelled
        self.action_space = spaces.Discrete(1 + 2 * board.n)
        self.observation_space = spaces.Dict({
            "readings": spaces.MultiDiscrete([self.no_reading + 1] * g),
            "probe": spaces.MultiDiscrete([board.width + 1, board.height + 1]),
            "busted": spaces.MultiBinary(g),
        })
        self.game: BustGame | None = None
        self.game_seed: int | None = None
        self.steps = 0
        self.show_ghosts = False
        self._probe: int | None = None
        self._render_state: dict[str, Any] = {}

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        super().reset(seed=seed)
        self.game_seed = int(seed) if seed is not None else next_game_seed(self.np_random)
        self.game = BustGame(self.world, make_inference(self.inference), self.game_seed)
        self.steps = 0
        self._probe = None
        if self.render_mode == "human":
            self.render()
        return self._observation(None), self._info()

    def step(self, action: int) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        game = self.game
        if game is None or game.over or self.steps >= self.max_moves:
            raise gym.error.ResetNeeded("the game is over (or not started): call reset()")
        a, n = int(action), self.board.n
        if not 0 <= a <= 2 * n:
            raise GhostbustersError(f"action {action!r} is not 0..{2 * n}")
        before = game.score
        readings = None
        if a == 0:
            game.wait()
        elif a <= n:
            readings = game.probe(a - 1)
        else:
            game.bust(a - 1 - n)
        self._probe = a - 1 if 0 < a <= n else None
        self.steps += 1
        terminated = game.won
        truncated = not terminated and self.steps >= self.max_moves
        if self.render_mode == "human":
            self.render()
        return (self._observation(readings), float(game.score - before), terminated, truncated,
                self._info())

    def _observation(self, readings: tuple[int | None, ...] | None) -> dict[str, np.ndarray]:
        game = self.game
        assert game is not None
        busted = game.busted
        if readings is None:
            values = np.full(self.num_ghosts, self.no_reading, dtype=np.int64)
        else:
            values = np.array([self.no_reading if r is None else r for r in readings],
                              dtype=np.int64)
        values[busted] = self.no_reading
        board = self.board
        probe = (board.xy[self._probe].astype(np.int64) if self._probe is not None
                 else np.array([board.width, board.height], dtype=np.int64))
        return {"readings": values, "probe": probe, "busted": busted.astype(np.int8)}

    def _info(self) -> dict[str, Any]:
        game = self.game
        assert game is not None
        return {"turn": game.turn, "score": game.score, "readings_taken": game.readings_taken,
                "wrong_busts": game.wrong_busts}

    def render(self) -> Any:
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: pass render_mode= to gym.make")
            return None
        game = self.game
        if game is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        if self.render_mode == "ansi":
            beliefs = game.beliefs
            marks = {int(np.argmax(beliefs[g])): str((g + 1) % 10)
                     for g in np.flatnonzero(beliefs.sum(axis=1) > 0).tolist()}
            if self.show_ghosts:
                marks.update({c: "G" for c in game.ghosts[game.ghosts >= 0].tolist()})
            text = self.board.ascii(marks)
            readings = " ".join(self.sensor.format(r) for r in game.readings)
            return f"{text}\ntime {game.turn}  score {game.score}  readings {readings}\n"
        return render_pixels(self)

    def _frame(self) -> Any:
        from ghostbusters.display import colours as pal
        from ghostbusters.display.frame import Frame

        game = self.game
        assert game is not None
        labels = self.sensor.labels or ()
        marks = {}
        for cell, readings in game.probes:
            seen = [r for r in readings if r is not None]
            if seen:  # the reddest reading: the nearest ghost
                marks[cell] = pal.READING_COLOURS.get(labels[min(seen)], pal.TEXT)
        return Frame(beliefs=game.beliefs, pacman=None, readings=game.readings, turn=game.turn,
                     score=game.score, title=f"bust mode (seed {self.game_seed})",
                     ghosts=game.ghosts.copy() if self.show_ghosts else None, numbers="all",
                     marks=marks)

    def close(self) -> None:
        if self._render_state.get("window") is not None:
            self._render_state["pygame"].display.quit()
            self._render_state.clear()
