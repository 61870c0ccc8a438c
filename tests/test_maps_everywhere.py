"""Maps saved anywhere (BOM, CRLF, trailing spaces, UTF-16, tabs), and property tests over
generated maps and generated game records: only GhostbustersError, never a traceback."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ghostbusters.board import load_layout, parse_layout, read_layout_file, shipped_layouts
from ghostbusters.errors import GhostbustersError, LayoutError
from ghostbusters.game.record import read_record, record_from_dict, record_to_dict

MAP = "%%%%%%\n%P  G%\n% %% %\n%G   %\n%%%%%%\n"


def _same(a, b) -> bool:
    return (a.n == b.n and np.array_equal(a.walls, b.walls) and np.array_equal(a.xy, b.xy)
            and np.array_equal(a.neighbours, b.neighbours) and a.pacman_start == b.pacman_start
            and a.ghost_starts == b.ghost_starts)


@pytest.mark.parametrize("encode", [
    lambda t: t.encode("utf-8"),
    lambda t: b"\xef\xbb\xbf" + t.encode("utf-8"),                  # UTF-8 with a BOM (Notepad)
    lambda t: t.replace("\n", "\r\n").encode("utf-8"),              # CRLF
    lambda t: "\n".join(r + "   " for r in t.split("\n")).encode(),  # trailing spaces
    lambda t: t.replace("\n", "\r\n").encode("utf-16"),             # UTF-16 with its BOM
    lambda t: b"\xff\xfe" + t.encode("utf-16-le"),
    lambda t: b"\xfe\xff" + t.encode("utf-16-be"),
    lambda t: t.encode("utf-32"),                                   # UTF-32 with its BOM
    lambda t: b"\xef\xbb\xbf" + t.replace("\n", "\r\n").encode() + b"\r\n\r\n",
])
def test_maps_saved_anywhere_read_as_the_same_board(tmp_path, encode):
    path = tmp_path / "m.lay"
    path.write_bytes(encode(MAP))
    assert _same(read_layout_file(path), parse_layout(MAP))


def test_shipped_maps_with_trailing_spaces_are_the_same_maps(tmp_path):
    for name, path in shipped_layouts().items():
        text = path.read_text(encoding="utf-8")
        padded = tmp_path / f"{name}.lay"
        padded.write_text("\n".join(r + "  " for r in text.split("\n")), encoding="utf-8")
        assert _same(read_layout_file(padded), load_layout(name)), name


def test_trailing_spaces_inside_the_width_are_open_cells():
    # The last column is open in row 2 only because of its trailing space.
    board = parse_layout("%%%%%\n%P G \n%%%%%\n")
    assert board.index(4, 1) >= 0


def test_a_tab_is_an_error_at_its_position(tmp_path):
    path = tmp_path / "t.lay"
    path.write_text("%%%%%\n%P\tG%\n%%%%%\n")
    with pytest.raises(LayoutError, match=r"t\.lay:2:3: a tab"):
        read_layout_file(path)


@pytest.mark.parametrize("row, col", [("%P G%\t", 6), ("%P G% \t ", 7), ("%P G%\t\t", 6)])
def test_a_trailing_tab_is_an_error_too_not_stripped(capsys, tmp_path, row, col):
    """Issue 22: trailing whitespace was stripped with its tabs; the README refuses a tab."""
    from ghostbusters.cli import main

    path = tmp_path / "t.lay"
    path.write_text(f"%%%%%\n{row}\n%%%%%\n")
    assert main(["run", "--layout", str(path), "--max-moves", "3"]) == 2
    err = capsys.readouterr().err
    assert err == (f"ghostbusters: error: {path}:2:{col}: a tab: maps use one character per "
                   "cell, so write open cells as spaces\n")


def test_a_short_row_is_still_ragged():
    with pytest.raises(LayoutError, match=r":2:5: ragged row: 4 characters where the map is 5"):
        parse_layout("%%%%%\n%PG \n%%%%%\n", source="m")


def test_utf16_without_a_bom_is_named(tmp_path):
    path = tmp_path / "u.lay"
    path.write_bytes(MAP.encode("utf-16-le"))
    with pytest.raises(LayoutError, match="NUL bytes; UTF-16 and UTF-32 need a byte-order mark"):
        read_layout_file(path)


def test_the_cli_reads_a_windows_map(tmp_path, capsys):
    from ghostbusters.cli import main

    path = tmp_path / "win.lay"
    path.write_bytes(b"\xef\xbb\xbf" + "\r\n".join(r + "  " for r in MAP.split("\n")).encode())
    assert main(["run", "--layout", str(path), "--max-moves", "10"]) == 0
    assert "win" in capsys.readouterr().out


# -- property tests over generated maps ---------------------------------------------------------

ANY_TEXT = st.text(alphabet=st.sampled_from(list("%PG .o\n\r\t Xx\ufeff\0é")), max_size=120)


@settings(max_examples=300, deadline=None)
@given(ANY_TEXT)
def test_parsing_any_text_raises_only_layout_errors(text):
    try:
        parse_layout(text, source="fuzz")
    except GhostbustersError as exc:
        assert "\n" not in str(exc)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=200))
def test_reading_any_bytes_raises_only_layout_errors(tmp_path, data):
    path = tmp_path / "fuzz.lay"
    path.write_bytes(data)
    try:
        read_layout_file(path)
    except GhostbustersError as exc:
        assert "\n" not in str(exc)


@st.composite
def valid_maps(draw):
    width, height = draw(st.integers(3, 9)), draw(st.integers(3, 7))
    inner = draw(st.lists(st.lists(st.sampled_from("%  ..o"), min_size=width, max_size=width),
                          min_size=height, max_size=height))
    cells = [(r, c) for r in range(height) for c in range(width)]
    picks = draw(st.lists(st.sampled_from(cells), min_size=2, max_size=5, unique=True))
    r, c = picks[0]
    inner[r][c] = "P"
    for r, c in picks[1:]:
        inner[r][c] = "G"
    rows = ["%" * (width + 2)] + ["%" + "".join(x) + "%" for x in inner] + ["%" * (width + 2)]
    return "\n".join(rows)


@settings(max_examples=200, deadline=None)
@given(valid_maps(), st.sampled_from(["\n", "\r\n"]), st.booleans())
def test_valid_maps_round_trip(text, newline, trailing):
    try:
        board = parse_layout(text)
    except LayoutError:  # a walled-in ghost or a cut-off Pacman: a valid refusal
        return
    again = parse_layout(board.text)
    assert _same(board, again)
    saved = newline.join(r + ("  " if trailing else "") for r in text.split("\n"))
    assert _same(board, parse_layout(saved))


# -- property tests over generated game records -------------------------------------------------

@st.composite
def records(draw):
    from ghostbusters.game.agents import make_agent
    from ghostbusters.game.loop import Hunter, play_game
    from ghostbusters.game.record import Recorder
    from ghostbusters.inference.spec import make_inference
    from ghostbusters.models.ghosts import make_ghost_model
    from ghostbusters.models.sensors import make_sensor
    from ghostbusters.world import World

    layout = draw(st.sampled_from(["open:3x3:2", "open:4x2", "oneHunt", "open:5x1"]))
    board = load_layout(layout)
    ghost = draw(st.sampled_from(["random", "clockwise:p=0.7", "stationary"]))
    sensor = draw(st.sampled_from(["sonar", "colour", "sonar:width=2"]))
    recorder = Recorder(seed=None)
    world = World(board, (make_ghost_model(ghost),) * len(board.ghost_starts), make_sensor(sensor),
                  max_moves=draw(st.integers(1, 15)))
    play_game(world, Hunter(make_inference("exact"),
                            make_agent(draw(st.sampled_from(["greedy", "random"])))),
              seed=draw(st.integers(0, 10**6)), listeners=[recorder])
    return recorder.record


def _equal(a, b) -> bool:
    return (a.seed == b.seed and a.max_moves == b.max_moves and _same(a.board, b.board)
            and np.array_equal(a.pacman, b.pacman) and np.array_equal(a.readings, b.readings)
            and np.array_equal(a.truth, b.truth)
            and [m.spec() for m in a.ghost_models] == [m.spec() for m in b.ghost_models]
            and a.sensor.spec() == b.sensor.spec() and a.result == b.result)


@settings(max_examples=40, deadline=None)
@given(records())
def test_records_round_trip(record):
    data = json.loads(json.dumps(record_to_dict(record)))
    assert _equal(record, record_from_dict(data))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(records(), st.floats(0, 1, exclude_max=True))
def test_truncated_records_are_one_line_errors(tmp_path, record, where):
    text = json.dumps(record_to_dict(record))
    path = tmp_path / "cut.json"
    path.write_text(text[: int(len(text) * where)])
    with pytest.raises(GhostbustersError) as exc:
        read_record(path)
    assert "\n" not in str(exc.value)


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**30), 10**30) | st.floats(allow_nan=False)
    | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner,
                                                                 max_size=3),
    max_leaves=6)


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value[:3]):
            yield from _paths(v, prefix + (i,))


@settings(max_examples=150, deadline=None)
@given(records(), st.data())
def test_any_wrong_value_anywhere_is_a_one_line_error(record, data):
    tree = record_to_dict(record)
    paths = [p for p in _paths(tree) if p]
    path = data.draw(st.sampled_from(paths))
    node = tree
    for key in path[:-1]:
        node = node[key]
    replacement = data.draw(JSON_VALUES)
    if isinstance(node, dict) and data.draw(st.booleans()):
        del node[path[-1]]
    else:
        node[path[-1]] = replacement
    try:
        record_from_dict(json.loads(json.dumps(tree)))
    except GhostbustersError as exc:
        assert "\n" not in str(exc)
