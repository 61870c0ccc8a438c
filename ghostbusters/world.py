"""The world of a game: board, ghost models, sensor and the options that define a game.

- :class:`World` -- the immutable value every part of the package takes whole: inference
  modules, agents, the game, views, environments and the grader. Parsed once from text by
  :meth:`World.from_spec` (the same specs as the command line), turned back into plain data by
  :meth:`World.to_plain` / :meth:`World.from_plain` (records, the grader's worker).
- :data:`DEFAULT_MAX_MOVES` -- a game's default length.

A world says nothing about a particular game (seed, positions) and nothing about an
algorithm: it is the model, as ``particles`` keeps its ``StateSpaceModel`` apart from the
filter that runs on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from ghostbusters.board import Board, load_layout, parse_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.ghosts import GhostModel, make_ghost_model
from ghostbusters.models.sensors import Sensor, make_sensor

DEFAULT_MAX_MOVES = 500


@dataclass(frozen=True, eq=False)
class World:
    """A game's world (see the module docstring).

    Attributes
    ----------
    board : the board (its arrays and derived tables are read-only).
    ghost_models : one model per ghost (equal specs share one object).
    sensor : Pacman's sensor.
    max_moves : the game ends after this many turns.
    """

    board: Board
    ghost_models: tuple[GhostModel, ...]
    sensor: Sensor
    max_moves: int = DEFAULT_MAX_MOVES

    def __post_init__(self) -> None:
        object.__setattr__(self, "ghost_models", tuple(self.ghost_models))
        starts = len(self.board.ghost_starts)
        if not 1 <= len(self.ghost_models) <= starts:
            raise GhostbustersError(f"{self.board.name} has {starts} ghost start(s); "
                                    f"asked for {len(self.ghost_models)} ghosts")
        if not isinstance(self.max_moves, int) or self.max_moves < 1:
            raise GhostbustersError(f"max_moves must be a whole number >= 1, got {self.max_moves!r}")

    @property
    def num_ghosts(self) -> int:
        return len(self.ghost_models)

    @property
    def n(self) -> int:
        """The number of cells."""
        return self.board.n

    @classmethod
    def from_spec(cls, layout: str | Board = "smallHunt", ghosts: str | Sequence[str] = "clockwise",
                  sensor: str = "sonar", num_ghosts: int | None = None,
                  max_moves: int = DEFAULT_MAX_MOVES) -> World:
        """A world from the command line's specs.

        Parameters
        ----------
        layout : a shipped map name, a ``.lay`` path, ``open:WxH[:G]``, or a :class:`Board`.
        ghosts : one model spec for every ghost, ``"a;b;..."`` or a list (one per ghost).
        sensor : the sensor spec.
        num_ghosts : how many ghosts (default: one per ghost start of the map).
        """
        board = layout if isinstance(layout, Board) else load_layout(layout)
        count = num_ghosts or len(board.ghost_starts)
        if count > len(board.ghost_starts):
            raise GhostbustersError(f"{board.name} has {len(board.ghost_starts)} ghost starts; "
                                    f"{count} ghosts is too many")
        specs = ([s for s in ghosts.split(";") if s.strip()] if isinstance(ghosts, str)
                 else list(ghosts))
        if not specs:
            raise GhostbustersError("no ghost model given")
        if len(specs) not in (1, count):
            raise GhostbustersError(f"{len(specs)} ghost models for {count} ghosts")
        made: dict[str, GhostModel] = {}
        for s in specs:
            if s.strip() not in made:
                made[s.strip()] = make_ghost_model(s.strip())
        models = [made[s.strip()] for s in specs]
        return cls(board, tuple(models * count if len(models) == 1 else models),
                   make_sensor(sensor), max_moves)

    def with_models(self, ghost_models: Sequence[GhostModel]) -> World:
        """The same world with other ghost models (what a filter is told, for example)."""
        return replace(self, ghost_models=tuple(ghost_models))

    def to_plain(self) -> dict[str, Any]:
        """The world as plain JSON data (map text, model specs, sensor spec, length)."""
        return {"layout": {"name": self.board.name, "text": self.board.text},
                "ghosts": [m.spec() for m in self.ghost_models],
                "sensor": self.sensor.spec(), "max_moves": self.max_moves}

    @classmethod
    def from_plain(cls, data: dict[str, Any], source: str = "<world>") -> World:
        """The inverse of :meth:`to_plain`, validated (one-line errors)."""
        try:
            layout = data["layout"]
            board = parse_layout(str(layout["text"]), source=source, name=str(layout["name"]))
            ghosts = [str(s) for s in data["ghosts"]]
            return cls.from_spec(board, ghosts, str(data["sensor"]), len(ghosts),
                                 int(data.get("max_moves", DEFAULT_MAX_MOVES)))
        except (KeyError, TypeError, ValueError) as exc:
            raise GhostbustersError(f"{source}: not a world description ({exc})") from None
