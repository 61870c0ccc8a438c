"""The classroom (ghostbusters.web.classroom) without a server: joins, turns, game ends, the
instructor's next game, the live view, and a restart resuming the class's game."""

from __future__ import annotations

import pytest

from ghostbusters.errors import GhostbustersError
from ghostbusters.web.class_store import ClassStore, class_path
from ghostbusters.web.classroom import (
    JOIN_CODE_LENGTH,
    Classroom,
    check_student_name,
    session_id,
)

SETUP = {"mode": "hunt", "layout": "smallHunt", "ghosts": "clockwise", "sensor": "sonar",
         "inference": "exact"}
CHOICES = {"layout": ["smallHunt", "openHunt"], "inference": ["exact", "particle"]}


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def room(tmp_path):
    store = ClassStore(class_path("cs", tmp_path))
    yield Classroom("cs", store, SETUP, CHOICES, seed=42, clock=Clock())
    store.close()


def _end(room, token, score, captured=1, seed=42):
    room.on_game_end(token, {"won": captured == 2, "score": score, "moves": 30, "captured": captured,
                             "ghosts": 2, "seed": seed, "text": "..."})


def test_codes_and_tokens(room):
    assert len(room.join_code) == JOIN_CODE_LENGTH and room.join_code.isalnum()
    assert room.admits(room.join_code) and room.admits(f" {room.join_code.lower()} ")
    assert not room.admits("") and not room.admits(None) and not room.admits(room.join_code[:-1])
    assert room.is_instructor(room.instructor_token)
    assert not room.is_instructor(room.join_code) and not room.is_instructor(None)
    assert len(room.instructor_token) >= 32
    other = Classroom("cs", room.store, SETUP)
    assert other.join_code != room.join_code or other.instructor_token != room.instructor_token


def test_names_are_cleaned():
    assert check_student_name("  Ann\x07 Lee  ", "t") == "Ann Lee"
    assert check_student_name("x" * 99, "t") == "x" * 40
    assert check_student_name("", "tok") == f"student-{session_id('tok')[:4]}"
    assert session_id("tok") != session_id("tol") and "tok" not in session_id("tok")


def test_every_student_plays_the_class_game_and_every_end_is_stored(room):
    assert room.game.number == 1 and room.game.seed == 42 and room.game.setup == SETUP
    first, second = room.setup_for("a", "Ann"), room.setup_for("b", "Bob")
    assert first.seed == second.seed == 42 and first.options == SETUP
    assert first.options is second.options  # one options object a game: checked once
    room.on_join("a", "Ann")
    room.on_join("b", "Bob")
    room.on_turn("a", {"turn": 3, "score": -3, "over": False})
    room.on_turn("nobody", {"turn": 1, "score": 0})  # not a student: ignored
    live = room.live()
    assert (live["joined"], live["playing"]) == (2, 2)
    assert [(s["name"], s["turn"], s["score"]) for s in live["students"]] == [("Bob", 0, 0),
                                                                              ("Ann", 3, -3)]
    _end(room, "a", 180, captured=2)
    _end(room, "b", 50, captured=1)
    _end(room, "b", 70, captured=1, seed=43)  # Bob pressed R: another seed, listed, not counted
    live = room.live()
    assert live["playing"] == 0 and {s["status"] for s in live["students"]} == {"finished"}
    assert [(r["student"], r["score"], r["seed"]) for r in live["results"]] == \
        [("Ann", 180, 42), ("Bob", 50, 42), ("Bob", 70, 43)]
    assert live["histogram"] == {"caught": [0, 1, 1], "missed": [2]}
    assert [r["session"] for r in room.store.results()] == [session_id("a"), session_id("b"),
                                                            session_id("b")]


def test_bust_results_count_misses(room):
    room.on_join("a", "Ann")
    room.on_game_end("a", {"won": True, "score": -25, "turns": 9, "readings": 5, "misses": 2,
                           "captured": 2, "ghosts": 2, "seed": 42, "text": ""})  # session.result_of
    (row,) = room.store.results()
    assert (row["turns"], row["missed"], row["caught"], row["ghosts"], row["won"]) == (9, 2, 2, 2, True)
    assert room.live()["histogram"] == {"caught": [0, 0, 1], "missed": [0, 0, 1]}


def test_idle_students_show_as_idle_and_leave(room):
    room.on_join("a", "Ann")
    room.clock.now += room.idle_after + 1
    assert room.live()["students"][0]["status"] == "idle" and room.live()["playing"] == 0
    room.on_turn("a", {"turn": 1, "score": -1, "over": False})
    assert room.live()["playing"] == 1
    room.on_leave("a")
    assert room.live()["joined"] == 0


def test_next_game_takes_only_the_servers_choices_and_tells_everyone(room):
    heard = []
    room.listeners.append(heard.append)
    room.on_join("a", "Ann")
    room.on_turn("a", {"turn": 5, "score": -5, "over": False})
    game = room.next_game({"layout": "openHunt", "inference": "particle"}, seed=7)
    assert (game.number, game.seed, game.setup["layout"], game.setup["inference"]) == \
        (2, 7, "openHunt", "particle")
    assert heard == [game] and room.setup_for("b", "").seed == 7
    assert room.setup_for("b", "").options["layout"] == "openHunt"
    assert room.live()["students"][0] | {"session": ""} == \
        {"name": "Ann", "session": "", "game": 2, "turn": 0, "score": 0, "status": "playing",
         "finished": 0}
    drawn = room.next_game()
    assert drawn.number == 3 and drawn.setup == game.setup and 0 <= drawn.seed < 2**31
    for bad, words in [({"layout": "/etc/passwd"}, "not one of the server's choices"),
                       ({"inference": "evil.py:Module"}, "not one of the server's choices"),
                       ({"path": "x"}, "no setting"), ({"sensor": "noisy"}, "not one of")]:
        with pytest.raises(GhostbustersError, match=words):
            room.next_game(bad)
    with pytest.raises(GhostbustersError, match="a seed is a whole number"):
        room.next_game(seed=-1)
    assert room.game.number == 3 and len(heard) == 2  # nothing started by a refusal


def test_a_setup_the_check_refuses_starts_nothing(tmp_path):
    def check(setup):
        if setup["layout"] == "openHunt":
            raise GhostbustersError("openHunt has 1 ghost start(s); asked for 2 ghosts")

    with ClassStore(class_path("c", tmp_path)) as store:
        room = Classroom("c", store, SETUP, CHOICES, seed=1, check=check)
        with pytest.raises(GhostbustersError, match="ghost start"):
            room.next_game({"layout": "openHunt"})
        assert store.latest_game().number == 1


def test_a_restarted_server_resumes_the_class_game_and_lists_its_results(tmp_path):
    path = class_path("cs", tmp_path)
    with ClassStore(path) as store:
        room = Classroom("cs", store, SETUP, CHOICES, seed=5)
        room.next_game({"layout": "openHunt"}, seed=9)
        room.on_join("a", "Ann")
        _end(room, "a", 99, seed=9)
    with ClassStore(path) as store:
        again = Classroom("cs", store, SETUP, CHOICES, seed=123)  # the file's game wins
        assert (again.game.number, again.game.seed, again.game.setup["layout"]) == (2, 9, "openHunt")
        assert again.join_code and again.live()["joined"] == 0
        assert [(r["student"], r["score"]) for r in again.live()["results"]] == [("Ann", 99)]
        assert again.live()["finished_all"] == 1
