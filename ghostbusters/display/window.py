"""The play and compare views: keyboard or agent play, compare panes, banner, help.

- :class:`PlaySetup` -- what ``ghostbusters play`` asked for (world, inference specs, agent,
  ``--record``, palette).
- :class:`Match` -- one game and its panes, with no pygame: the first inference spec is
  Pacman's (it drives the agent, or just shows beliefs for a person at the keys), the others
  are :class:`~ghostbusters.game.loop.Watcher` s on the same session, and every pane's
  total-variation distance to an exact pane (added unseen if none is shown) is kept live.
  :meth:`Match.retune` plays on with new models and modules (the live controls).
- :class:`PlayWindow` -- the ``play`` view: draws a match's panes side by side through the
  frame renderer and handles its key table (:data:`PLAY_KEYS`: moves, pause, speed, toggles,
  Shift+D particles, the live ``[ ] { } < >`` of :mod:`~ghostbusters.display.live`, restart;
  help, quit, resizing, the camera and the clock are the shell's, in
  :class:`~ghostbusters.display.window_base.BoardWindow`). It draws on any Surface, so tests
  and recordings run off-screen.
- :class:`CompareWindow` -- the same with one pane per module (the ``compare`` view).
- :func:`particles_of` -- a module's particles per ghost, for the dots.
- :func:`run_window`, :func:`run_headless` -- the view's loop, and a game played off-screen to
  its end under the agent.

With ``--record`` every turn's frame goes to the recording (:mod:`~ghostbusters.display.export`:
a GIF, an MP4 or PNGs in a folder) and every game to a JSON game record
(:class:`~ghostbusters.game.record.Recorder`): the first game ``DIR/game.json`` (or ``out.json``
beside ``out.gif``), games after a restart ``game-SEED.json``; a game left before its end is
saved as a partial record; live changes are listed in its ``meta["changes"]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.analysis.metrics import tv_distance
from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import BoardView
from ghostbusters.display.camera import DEFAULT_VIEWPORT, fit_scale
from ghostbusters.display.defaults import DEFAULTS
from ghostbusters.display.export import DEFAULT_FPS, TurnRange, is_animation, open_recording
from ghostbusters.display.frame import Frame, MostLikely, Pacman, Particles, TrueGhosts
from ghostbusters.display.layers import HUNT_LEGEND
from ghostbusters.display.live import Tuning, install_models
from ghostbusters.display.render import PANE_GAP, Renderer
from ghostbusters.display.shell import NoDisplayError as NoDisplayError
from ghostbusters.display.shell import open_screen as open_screen
from ghostbusters.display.shell import register_view, run_loop
from ghostbusters.display.window_base import COMMON_KEYS, SPEED_KEYS, BoardWindow, Key
from ghostbusters.display.window_base import MIN_FPS as MIN_FPS
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import GameResult, GameSession, Hunter, Listener, TurnEvent, Watcher
from ghostbusters.game.record import Recorder, record_path
from ghostbusters.inference.base import InferenceModule
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor
from ghostbusters.world import World


def total_variation(beliefs: np.ndarray, reference: np.ndarray) -> float:
    """Mean over the ghosts alive in ``reference`` of ``0.5 * sum |b - ref|``."""
    alive = reference.sum(axis=1) > 0
    if not alive.any():
        return 0.0
    return float(tv_distance(beliefs[alive], reference[alive]).mean())


def _is_exact(spec: str) -> bool:
    return spec.strip() == "exact"


@dataclass
class PlaySetup:
    """The world and the players of ``ghostbusters play``.

    ``record`` is the ``--record`` target (a folder, ``.gif`` or ``.mp4``), written at
    ``record_fps`` frames a second, only the turns in ``turns``; ``force`` replaces earlier
    output. ``palette`` names the ghost hues, ``belief_scale`` how beliefs become brightness
    (the defaults: :data:`~ghostbusters.display.defaults.DEFAULTS`). ``allow_truth`` lets
    ``agent`` be one that sees the true ghost cells (``clairvoyant``, an evaluation bound):
    the ``play`` and ``snapshot`` commands allow it, since the board shows the true ghosts
    anyway when asked; by default it is refused, as everywhere the truth must not reach
    Pacman. ``window`` is the view
    class to open (a plug-in's subclass of :class:`PlayWindow`); ``None``: the play view, or
    the compare view for several specs.
    """

    world: World
    specs: Sequence[str] = ("exact",)
    options: dict[str, object] = field(default_factory=dict)
    agent: str | None = None
    seed: int = 0
    fps: float = 8.0
    zoom: float = DEFAULTS.zoom
    show_ghosts: bool = DEFAULTS.show_ghosts
    record: Path | None = None
    record_fps: float | None = None
    turns: TurnRange = field(default_factory=TurnRange)
    force: bool = False
    palette: str = DEFAULTS.palette
    belief_scale: str = DEFAULTS.belief_scale
    allow_truth: bool = False
    window: type[PlayWindow] | None = None

    @property
    def board(self) -> Board:
        return self.world.board

    @property
    def ghost_models(self) -> Sequence[GhostModel]:
        return self.world.ghost_models

    @property
    def sensor(self) -> Sensor:
        return self.world.sensor

    def game_record_path(self) -> Path | None:
        """Where the game record goes: ``DIR/game.json``, or ``out.json`` beside ``out.gif``."""
        if self.record is None:
            return None
        target = Path(self.record)
        return target.with_suffix(".json") if is_animation(target) else target / "game.json"


class _History(Listener):
    """The evidence of the game so far (to re-run rebuilt modules on)."""

    def __init__(self) -> None:
        self.evidences: list[Evidence] = []

    def on_start(self, game: Any, streams: Any) -> None:
        self.evidences = []

    def on_turn(self, event: TurnEvent) -> None:
        # Without its cached likelihoods: on a million cells those are 8 MB a ghost a turn.
        self.evidences.append(event.evidence.lean())


class Match:
    """One game with one pane per inference spec (see the module docstring).

    ``listeners`` hear the game too (e.g. a :class:`~ghostbusters.game.record.Recorder`).
    """

    def __init__(self, setup: PlaySetup, seed: int, listeners: Sequence[Listener] = ()) -> None:
        self.setup = setup
        self.seed = seed
        specs = list(setup.specs)
        self.specs = specs
        modules = [make_inference(s, **setup.options) for s in specs]
        # A person at the keys still gets beliefs: the Hunter's module runs, the agent idles.
        self.hunter = Hunter(modules[0], make_agent(setup.agent or "stop",
                                                    allow_truth=setup.allow_truth))
        self.watchers = [Watcher(m, k) for k, m in enumerate(modules[1:])]
        self.reference: int | Watcher | None = None
        if len(specs) > 1:
            exact = [k for k, s in enumerate(specs) if _is_exact(s)]
            if exact:
                self.reference = exact[0]
            else:
                self.reference = Watcher(make_inference("exact"), len(specs))
        self.history = _History()
        heard: list = [self.history, *self.watchers]
        if isinstance(self.reference, Watcher):
            heard.append(self.reference)
        heard += list(listeners)
        self.session = GameSession(setup.world, self.hunter, seed=seed, listeners=heard)
        self.event: TurnEvent = self.session.start()

    @property
    def over(self) -> bool:
        return self.session.over

    @property
    def result(self) -> GameResult | None:
        return self.session.result

    def pane_beliefs(self) -> list[np.ndarray]:
        """(G, n) beliefs of each pane, the driving module first."""
        return [self.event.beliefs] + [w.beliefs for w in self.watchers]

    def pane_modules(self) -> list[Any]:
        return [self.hunter.inference] + [w.inference for w in self.watchers]

    def distances(self) -> list[float | None]:
        """Each pane's total-variation distance to the exact reference (``None``: no compare)."""
        if self.reference is None:
            return [None] * len(self.specs)
        panes = self.pane_beliefs()
        ref = self.reference.beliefs if isinstance(self.reference, Watcher) \
            else panes[self.reference]
        return [total_variation(b, ref) for b in panes]

    def step(self, move: int | None = None) -> TurnEvent | None:
        """One turn (``move=None``: the agent's); ``None`` if the game is over or the move is
        into a wall."""
        if self.over:
            return None
        if move is not None and self.setup.board.neighbours[self.event.evidence.pacman,
                                                              move] < 0:
            return None
        self.event = self.session.advance(move)
        return self.event

    def retune(self, ghost_models: Sequence[GhostModel], sensor: Sensor, specs: Sequence[str],
               change: int) -> None:
        """Play on with new models and inference specs (see :mod:`~ghostbusters.display.live`):
        the world samples from the new models; every module is rebuilt, seeded from the game's
        extra stream ``1000 * change + pane``, and re-run on the readings so far."""
        game = self.session.game
        install_models(game, ghost_models, sensor)
        self.specs = list(specs)
        streams = self.session.streams
        watchers: list[Watcher] = list(self.watchers)
        if isinstance(self.reference, Watcher):
            watchers.append(self.reference)
        holders: list[Any] = [self.hunter, *watchers]
        new_specs = self.specs + (["exact"] if isinstance(self.reference, Watcher) else [])
        for k, (holder, spec) in enumerate(zip(holders, new_specs)):
            module = make_inference(spec, **self.setup.options)
            module.initialize(game.world, streams.extra(1000 * change + k))
            for ev in self.history.evidences:
                module.update(ev)
            holder.inference = module
        self.event = replace(self.event, beliefs=self.hunter.inference.beliefs)


def particles_of(module: InferenceModule, num_ghosts: int) -> list[np.ndarray] | None:
    """Each ghost's particle cells, if ``module`` keeps particles (its ``particle_set()``,
    through any wrapper); ``None`` otherwise."""
    found = module.particle_set()
    cells = None if found is None else found.by_ghost
    return None if cells is None or cells.shape[0] != num_ghosts else list(cells)


MOVE_KEYS = {
    "up": 1, "w": 1, "down": 2, "s": 2, "right": 3, "d": 3, "left": 4, "a": 4,
    "space": 0, ".": 0,
}

#: The play view's keyboard (help is generated from it).
PLAY_KEYS: tuple[Key, ...] = (
    Key(tuple(MOVE_KEYS), "arrows / WASD", "move (one turn a press); Space stays", "move_key"),
    Key(("p",), "P", "pause / resume the agent", "toggle_pause"),
    *SPEED_KEYS,
    Key(("g",), "G", "show / hide the true ghosts", "toggle_ghosts"),
    Key(("b",), "B", "beliefs on / off", "toggle_beliefs"),
    Key(("n",), "N", "each ghost's most likely cell", "toggle_numbers"),
    Key((), "Shift+D", "particles as dots (particle filters)", "toggle_particles", ("D",)),
    Key(("[",), "[ / ]", "sensor noise down / up", "tune", ("[",)),
    Key(("]",), "", "", "tune", ("]",)),
    Key((), "{ / }", "particles halved / doubled", "tune", ("{", "}")),
    Key((), "< / >", "ghosts' p down / up", "tune", ("<", ">")),
    Key(("r",), "R", "restart with the next seed", "restart"),
    *COMMON_KEYS,
)
#: What each tuning key changes, and which way.
TUNE_CHARS = {"[": ("width", False), "]": ("width", True), "{": ("particles", False),
              "}": ("particles", True), "<": ("p", False), ">": ("p", True)}


@register_view
class PlayWindow(BoardWindow):
    """A match drawn as panes side by side, with the keyboard and the agent's clock.

    Parameters
    ----------
    setup : what to play.
    screen : the Surface to draw on (the display's, or an off-screen one); ``None`` makes an
        off-screen Surface of the right size.
    """

    name = "play"
    KEYS = PLAY_KEYS
    HINT = "H: help \u00b7 arrows: move"
    #: The layers its legend explains, in order.
    LEGEND = HUNT_LEGEND
    MOVE_KEYS = MOVE_KEYS
    pane_gap = PANE_GAP

    def __init__(self, setup: PlaySetup, screen: Any = None) -> None:
        super().__init__(screen)
        self.setup = setup
        self.seed = setup.seed
        self.fps = float(setup.fps)
        self.paused = False
        self.show_ghosts = setup.show_ghosts
        self.show_beliefs = True
        self.numbers = DEFAULTS.numbers
        self.belief_scale = setup.belief_scale
        self.show_particles = False
        self.show_speed = True  # the agent's speed in the status bar (not in snapshots)
        self.message = ""
        self.cell = fit_scale(setup.board, len(setup.specs), setup.zoom)
        self._make_views(self.cell)
        self.screen = self._own_screen(screen)
        self.recorder: Recorder | None = None
        self.first_seed = setup.seed
        if setup.record is not None:
            self.recording = open_recording(setup.record, setup.record_fps or DEFAULT_FPS,
                                            setup.turns, setup.force)
        self.new_game(self.seed)

    # -- state ------------------------------------------------------------------------------

    @property
    def panes(self) -> int:  # type: ignore[override]
        return len(self.views)

    @property
    def view(self) -> BoardView:  # type: ignore[override]  # read-only here: the first pane's
        """The first pane's view (all panes share its sizes)."""
        return self.views[0]

    @property
    def size(self) -> tuple[int, int]:
        return self.renderer.size

    def _make_views(self, cell: float) -> None:
        s = self.setup
        self.renderer = Renderer(s.board, cell, len(s.ghost_models), s.sensor, len(s.specs),
                                 s.palette, viewport=self.pane_viewport(len(s.specs)),
                                 legend=self.LEGEND, belief_scale=self.belief_scale)
        self.views = self.renderer.views

    def new_game(self, seed: int) -> None:
        self.save_record()  # the game being left, if it has not ended (and so saved) yet
        self.seed = seed
        s = self.setup
        self.ghost_models, self.sensor, self.specs = list(s.ghost_models), s.sensor, list(s.specs)
        self.tuning = Tuning.of(s.sensor, s.ghost_models, s.specs,
                                s.options.get("particles"))  # type: ignore[arg-type]
        listeners = []
        if s.record is not None:
            self.recorder = Recorder(self.record_file(seed), seed=seed, meta={
                "agent": s.agent or "keyboard", "inference": s.specs[0],
                "source": "ghostbusters play"}, force=s.force, make_parents=True)
            listeners.append(self.recorder)
        self.match = Match(s, seed, listeners)
        self._due = 0.0
        self._record()

    def record_file(self, seed: int) -> Path | None:
        """The game record of the game with ``seed`` under ``--record`` (``None`` without)."""
        path = self.setup.game_record_path()
        if path is None:
            return None
        return path if seed == self.first_seed else record_path(path, seed)

    def save_record(self) -> None:
        """Write the current game's record now if it has not ended (an ended game saved itself)."""
        if self.recorder is not None and not self.match.over and self.recorder.path is not None:
            self.recorder.save(self.recorder.path)

    def close(self) -> None:
        """The window is closing: keep the record of an unfinished game, write the animation."""
        self.save_record()
        written = self.finish_recording()
        if written:
            print(f"recorded {written}")
        if not self.offscreen:
            print(self.final_score())

    # -- input ------------------------------------------------------------------------------

    def move_key(self, name: str, char: str) -> None:
        if self.setup.agent is None and not self.paused:
            if self.match.step(self.MOVE_KEYS[name]) is not None:
                self._record()

    def toggle_pause(self, name: str, char: str) -> None:
        self.paused = not self.paused

    def toggle_ghosts(self, name: str, char: str) -> None:
        self.show_ghosts = not self.show_ghosts

    def toggle_beliefs(self, name: str, char: str) -> None:
        self.show_beliefs = not self.show_beliefs

    def toggle_numbers(self, name: str, char: str) -> None:
        self.numbers = not self.numbers

    def toggle_particles(self, name: str, char: str) -> None:
        self.show_particles = not self.show_particles

    def restart(self, name: str, char: str) -> None:
        self.new_game(self.seed + 1)

    def tune(self, name: str, char: str) -> None:
        """A live setting one step up or down (see :mod:`~ghostbusters.display.live`)."""
        what, up = TUNE_CHARS.get(char) or TUNE_CHARS.get(name) or ("", False)
        if self.match.over:
            return
        new = self.tuning.step(what, up)
        if new is None:
            self.message = {"width": "this sensor has no noise width",
                            "p": "these ghosts have no p",
                            "particles": "no particle filter here"}.get(what, "") \
                if self.tuning.step(what, not up) is None else "at its limit"
            return
        self.tuning = new
        self.ghost_models = new.ghost_models(self.ghost_models)
        self.sensor = new.sensor(self.sensor)
        self.specs = new.specs(self.setup.specs)
        self.match.retune(self.ghost_models, self.sensor, self.specs, new.changes)
        for view in self.views:
            view.sensor = self.sensor
        self.message = ""
        turn = self.match.event.evidence.turn
        if self.recorder is not None:
            self.recorder.meta.setdefault("changes", []).append(
                {**new.as_meta(turn), "sensor": self.sensor.spec(),
                 "ghosts": [m.spec() for m in self.ghost_models], "inference": self.specs})

    def tick(self, seconds: float) -> int:
        """Let ``seconds`` pass on the agent's clock; returns the turns played."""
        if self.setup.agent is None or self.paused or self.match.over:
            return 0
        return self._run_clock(seconds, lambda: not self.match.over, self._agent_turn)

    def _agent_turn(self) -> None:
        self.match.step()
        self._record()

    # -- drawing ----------------------------------------------------------------------------

    def frames(self) -> list[Frame]:
        """One :class:`Frame` per pane for the current turn."""
        m, ev = self.match, self.match.event
        obs = ev.evidence
        tv = m.distances()
        agent = self.setup.agent or "keyboard"
        status = self.message or self.tuning.describe(self.sensor.name)
        if self.hint():  # under an agent the arrows do nothing: only H is worth saying
            status = f"{self.hint() if self.setup.agent is None else BoardWindow.HINT}    {status}"
        frames = []
        modules = m.pane_modules()
        for k, (spec, beliefs) in enumerate(zip(m.specs, m.pane_beliefs())):
            if tv[k] is not None:
                note = f"TV {tv[k]:.3f}" + ("  (exact)" if tv[k] == 0 and _is_exact(spec) else "")
            else:
                note = f"{agent}" + (f" {self.fps:g}/s" if self.setup.agent and self.show_speed else "")
            if k == 0 and self.paused:
                note = "paused  " + note
            title = spec + ("  drives" if k == 0 and len(m.specs) > 1 else "") + \
                f"   seed {m.seed}"
            particles = particles_of(modules[k], len(self.ghost_models)) \
                if self.show_particles else None
            if particles is not None:  # a caught ghost's particles are pinned, not shown
                particles = [p if r is not None else p[:0] for p, r in zip(particles, obs.readings)]
            overlays: list = [] if obs.pacman is None else [Pacman(obs.pacman, ev.move)]
            if self.show_ghosts:
                overlays.append(TrueGhosts(ev.ghosts))
            if particles is not None:
                overlays.append(Particles(particles))
            if self.numbers:
                overlays.append(MostLikely())
            frames.append(Frame(
                beliefs=beliefs, readings=tuple(obs.reading_list()), turn=obs.turn, score=ev.score,
                title=title, note=note, status=status if k == 0 else "",
                show_beliefs=self.show_beliefs, overlays=overlays,
            ))
        return frames

    def help_lines(self) -> list[str]:
        return ["Goal: catch every ghost by moving onto its cell, in as few turns as you can. "
                "You never see the ghosts: each turn a reading per ghost (its noisy distance to "
                "Pacman, under the board) updates the beliefs, each ghost's in its own hue; "
                "the brighter a cell, the likelier that ghost is there."]

    def final_score(self) -> str:
        """The line printed when the window closes."""
        ev, r = self.match.event, self.match.result
        if r is not None:
            return f"{'won' if r.won else 'lost'}: score {r.score}, {r.moves} turns, " \
                f"{r.captured}/{r.ghosts} ghosts caught (seed {self.seed})"
        return f"left at turn {ev.evidence.turn}: score {ev.score} (seed {self.seed})"

    def draw(self) -> Any:
        """Draw the panes, then the banner or the help on top; returns the Surface."""
        self.renderer.draw(self.screen, self.frames())
        if self.match.over and self.match.result is not None:
            self._banner(self.match.result)
        if self.help:
            self._help_box("Keys" if len(self.views) == 1 else "Compare keys")
        return self.screen

    def _banner(self, r: GameResult) -> None:
        colour = pal.BANNER_WON if r.won else pal.BANNER_LOST
        head = "WON" if r.won else "LOST"
        self._box([(f"{head}   score {r.score}", colour),
                   (f"{r.moves} turns, {r.captured}/{r.ghosts} ghosts caught", pal.TEXT),
                   ("R: play again (next seed)    Q: quit", pal.DIM_TEXT)], colour)

    def _record(self) -> None:
        """With ``--record``, keep this turn's frame."""
        turn = self.match.event.evidence.turn
        self.capture(turn, f"game{self.seed}_turn{turn:04d}")


@register_view
class CompareWindow(PlayWindow):
    """The compare view: one pane per inference module on the same game (``play --compare``)."""

    name = "compare"


def make_play_window(setup: PlaySetup, screen: Any = None) -> PlayWindow:
    """``setup.window``, else the play view, or the compare view for several specs."""
    cls = setup.window or (CompareWindow if len(setup.specs) > 1 else PlayWindow)
    return cls(setup, screen)


def _pane_viewport(panes: int) -> tuple[int, int]:
    w, h = DEFAULT_VIEWPORT  # fit_scale shares this width among the panes
    return (max(200, w // panes), h)


def run_window(setup: PlaySetup) -> int:
    """Open the window and play until the player quits; :class:`NoDisplayError` without one.
    With ``--record`` an animation is written when the window closes (it keeps every game
    played in it), which the window says as it opens."""
    size = Renderer(setup.board, fit_scale(setup.board, len(setup.specs), setup.zoom),
                    len(setup.ghost_models), setup.sensor, len(setup.specs), setup.palette,
                    viewport=_pane_viewport(len(setup.specs))).size

    def opened(screen: Any) -> PlayWindow:
        window = make_play_window(setup, screen)
        if setup.record is not None and is_animation(setup.record):
            print(f"recording to {setup.record}: written when the window closes (Q)", flush=True)
        return window

    return run_loop(opened, size)


def run_headless(setup: PlaySetup) -> GameResult:
    """Play one game off-screen to its end under the agent, recording every turn."""
    if setup.agent is None:
        raise GhostbustersError("an off-screen game needs --agent (nobody is at the keys)")
    window = make_play_window(setup)
    while not window.match.over:
        window.match.step()
        window._record()
    window.close()
    assert window.match.result is not None
    return window.match.result
