"""``ghostbusters/Hunt-v0``: the hunt of ``ghostbusters run`` as a Gymnasium environment.

- :func:`load_gymnasium` -- Gymnasium, or a one-line error naming the ``[gym]`` extra.
- :func:`make_world` -- the :class:`~ghostbusters.world.World` of the CLI's specs (``layout=``,
  ``ghosts=``, ``sensor=``, ``num_ghosts=``, ``max_moves=``), as ``ghostbusters run`` builds it.
- :func:`hunt_observation_space`, :func:`encode_readings` -- the observation: Pacman's
  ``(x, y)`` and one reading per ghost, :func:`captured_code` for a captured ghost.
- :func:`next_game_seed` -- the seed of the next game when ``reset()`` is given none.
- :class:`HuntEnv` -- one game, played by :class:`ghostbusters.game.rules.Game` (the engine of
  ``ghostbusters run``; nothing here re-implements a rule).

What "the same game" means
--------------------------
``reset(seed=s)`` starts the game that ``ghostbusters run --seed s`` plays: the world stream of
:func:`ghostbusters.game.rules.streams` moves the ghosts and draws the readings, so for the same
moves the ghosts, readings, captures, score and end are identical (a test plays the greedy
hunter's moves through the env and compares with :func:`play_game`). ``reset()`` without a seed
draws the next game's seed from the env's ``np_random`` (seeded by the last ``reset(seed=)``),
as Gymnasium does; ``game_seed`` says which game is being played.

A move into a wall leaves Pacman where he is (it is Stop); ``info["action_mask"]`` marks the
legal moves. The reward is the change of the score (-1 a turn, +200 a capture).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.rules import DEFAULT_MAX_MOVES, Game, streams
from ghostbusters.models.sensors import Sensor
from ghostbusters.world import World

MAX_MOVES = DEFAULT_MAX_MOVES


def load_gymnasium() -> Any:
    """The ``gymnasium`` module; ``GhostbustersError`` naming the extra if it is missing."""
    try:
        import gymnasium
    except ImportError:
        raise GhostbustersError(
            "the Gymnasium environments need gymnasium: pip install 'ghostbusters[gym]'"
        ) from None
    return gymnasium


gym = load_gymnasium()
spaces = gym.spaces


def make_world(layout: str = "smallHunt", ghosts: str = "clockwise", sensor: str = "sonar",
               num_ghosts: int | None = None, max_moves: int = MAX_MOVES) -> World:
    """The world of ``ghostbusters run --layout L --ghosts M --sensor S --num-ghosts K
    --max-moves T``."""
    return World.from_spec(layout=layout, ghosts=ghosts, sensor=sensor, num_ghosts=num_ghosts,
                           max_moves=int(max_moves))


def captured_code(board: Board, sensor: Sensor) -> int:
    """The reading that stands for a captured ghost: one more than the sensor's largest."""
    return int(sensor.table(board).shape[1])


def hunt_observation_space(board: Board, num_ghosts: int, sensor: Sensor) -> Any:
    """``Dict(pacman=MultiDiscrete([W, H]), readings=MultiDiscrete([R + 1] * G))``."""
    return spaces.Dict({
        "pacman": spaces.MultiDiscrete([board.width, board.height]),
        "readings": spaces.MultiDiscrete([captured_code(board, sensor) + 1] * num_ghosts),
    })


def encode_readings(readings: np.ndarray, code: int) -> np.ndarray:
    """(G,) int64 readings with ``code`` where a ghost gave none (``NO_READING``: captured)."""
    return np.where(readings < 0, np.int64(code), readings)  # int64 already: no astype


def next_game_seed(rng: np.random.Generator) -> int:
    """The seed of the next game, drawn from an env's own seeding generator."""
    return int(rng.integers(2**63 - 1))


class HuntEnv(gym.Env):  # type: ignore[name-defined]  # gym: loaded, untyped here
    """One hunt (see the module docstring).

    Parameters
    ----------
    layout, ghosts, sensor, num_ghosts : the world, as the CLI's options.
    max_moves : the game's length (``--max-moves``); the game is truncated there.
    render_mode : ``"human"``, ``"rgb_array"`` or ``"ansi"``.
    cell_size : pixels per cell of the rendered board.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array", "ansi"], "render_fps": 8}

    def __init__(self, layout: str = "smallHunt", ghosts: str = "clockwise",
                 sensor: str = "sonar", num_ghosts: int | None = None,
                 max_moves: int = MAX_MOVES, render_mode: str | None = None,
                 cell_size: int = 24) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise GhostbustersError(
                f"render_mode {render_mode!r}: choose from {', '.join(self.metadata['render_modes'])}"
            )
        self.world = make_world(layout, ghosts, sensor, num_ghosts, max_moves)
        self.board, self.ghost_models, self.sensor = (self.world.board, self.world.ghost_models,
                                                      self.world.sensor)
        self.num_ghosts = self.world.num_ghosts
        self.max_moves = self.world.max_moves
        self.render_mode = render_mode
        self.cell_size = int(cell_size)
        self.captured_code = captured_code(self.board, self.sensor)
        self.observation_space = hunt_observation_space(self.board, self.num_ghosts, self.sensor)
        self.action_space = spaces.Discrete(5)
        self.game: Game | None = None
        self.game_seed: int | None = None
        #: Beliefs the renderer colours the board with (set by ``BeliefObservation``).
        self.shown_beliefs: np.ndarray | None = None
        self.show_ghosts = False
        self._legal = (self.board.neighbours >= 0).astype(np.int8)
        self._cell_xy = self.board.xy.astype(np.int64)  # the observation's coordinates
        self._render_state: dict[str, Any] = {}

    # -- the Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        super().reset(seed=seed)
        self.game_seed = int(seed) if seed is not None else next_game_seed(self.np_random)
        self.streams = streams(self.game_seed)
        self.game = Game(self.world, self.streams.world)
        self.shown_beliefs = None
        if self.render_mode == "human":
            self.render()
        return self._observation(), self._info()

    def step(self, action: int) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        game = self.game
        if game is None or game.over:
            raise gym.error.ResetNeeded("the game is over (or not started): call reset()")
        move = int(action)
        if not 0 <= move < 5:
            raise GhostbustersError(f"action {action!r} is not a move 0..4")
        if self._legal.item(game.pacman, move) == 0:
            move = 0  # into a wall: Pacman stays put
        before = game.score
        game.step(move)
        terminated = game.won
        truncated = game.over and not terminated
        if self.render_mode == "human":
            self.render()
        return (self._observation(), float(game.score - before), terminated, truncated,
                self._info())

    def render(self) -> Any:
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: pass render_mode= to gym.make")
            return None
        if self.game is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        if self.render_mode == "ansi":
            return self._ansi()
        return render_pixels(self)

    def close(self) -> None:
        if self._render_state.get("window") is not None:
            pg = self._render_state["pygame"]
            pg.display.quit()
            self._render_state.clear()

    # -- helpers ------------------------------------------------------------------------------

    def _observation(self) -> dict[str, np.ndarray]:
        game = self.game
        assert game is not None
        return {
            "pacman": self._cell_xy[game.pacman].copy(),
            "readings": encode_readings(game.evidence.readings, self.captured_code),
        }

    def _info(self) -> dict[str, Any]:
        game = self.game
        assert game is not None
        return {"turn": game.turn, "score": game.score, "action_mask": self._legal[game.pacman].copy()}

    def _beliefs_to_show(self) -> np.ndarray:
        if self.shown_beliefs is not None:
            return self.shown_beliefs
        return np.zeros((self.num_ghosts, self.board.n))

    def _frame(self) -> Any:
        from ghostbusters.display.frame import Frame

        game = self.game
        assert game is not None
        return Frame(beliefs=self._beliefs_to_show(), pacman=game.pacman,
                     readings=game.evidence.reading_list(), turn=game.turn, score=game.score,
                     title=f"{self.board.name} (seed {self.game_seed})",
                     ghosts=game.ghosts.copy() if self.show_ghosts else None)

    def _ansi(self) -> str:
        from ghostbusters.display.text import render_text

        game = self.game
        assert game is not None
        board = render_text(self.board, game.pacman, self._beliefs_to_show(),
                            game.ghosts if self.show_ghosts else None)
        readings = " ".join(self.sensor.format(r) for r in game.evidence.reading_list())
        return f"{board}\nturn {game.turn}  score {game.score}  readings {readings}\n"


def render_pixels(env: Any) -> np.ndarray | None:
    """``render_mode`` ``rgb_array`` (the ``(H, W, 3)`` uint8 frame) or ``human`` (shown in a
    window, ``None``) of an env with a display ``_frame()``: drawn off-screen by the display's
    one frame renderer (:func:`ghostbusters.display.render.render_frame`)."""
    from ghostbusters.display.render import FrameSpec, render_frame

    rgb = render_frame(FrameSpec(env.board, env._frame(), sensor=env.sensor,
                                 num_ghosts=env.num_ghosts, cell=env.cell_size))
    if env.render_mode == "rgb_array":
        return rgb
    _show_window(env, rgb)
    return None


def _show_window(env: Any, rgb: np.ndarray) -> None:
    """``render_mode="human"``: show a frame in a pygame window at ``render_fps``."""
    from ghostbusters.display.pygame_import import load_pygame

    state = env._render_state
    if state.get("window") is None:
        pg = state["pygame"] = load_pygame()
        pg.display.init()
        state["window"] = pg.display.set_mode((rgb.shape[1], rgb.shape[0]))
        pg.display.set_caption("ghostbusters")
        state["clock"] = pg.time.Clock()
    pg = state["pygame"]
    pg.surfarray.blit_array(state["window"], rgb.transpose(1, 0, 2))
    pg.event.pump()
    pg.display.flip()
    state["clock"].tick(env.metadata["render_fps"])
