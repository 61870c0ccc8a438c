"""Issue 13's reproducers: each gives one line and exit code 2, or works where it is valid."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ghostbusters import budget
from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> bool:
    return err.count("\n") == 1 and err.startswith("ghostbusters: error: ") and "Traceback" not in err


def _argparse_refuses(capsys, argv: list[str], words: str) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "Traceback" not in err
    assert err.splitlines()[-1].startswith("ghostbusters") and words in err.splitlines()[-1]


@pytest.fixture(scope="module")
def short_record(tmp_path_factory):
    path = tmp_path_factory.mktemp("refusals") / "game.json"
    assert main(["run", "--seed", "3", "--max-moves", "8", "--record", str(path)]) == 0
    return path


# -- boards -------------------------------------------------------------------------------------

@pytest.mark.parametrize("layout", ["open:5x1", "open:2x1", "open:1x2", "open:1x7", "open:5x1:4"])
def test_one_row_or_one_column_rooms_play(capsys, layout):
    code, out, _ = _run(capsys, "run", "--layout", layout, "--max-moves", "30")
    assert code == 0 and "game   1" in out


def test_crowded_rooms_get_every_ghost_they_ask_for():
    from ghostbusters.board import load_layout

    for spec, ghosts in [("open:5x1:4", 4), ("open:3x3:8", 8), ("open:2x2:3", 3)]:
        assert len(set(load_layout(spec).ghost_starts)) == ghosts


# -- records ------------------------------------------------------------------------------------

@pytest.mark.parametrize("command", [["replay", "/dev/zero"],
                                     ["play", "--replay", "/dev/zero"],
                                     ["snapshot", "--replay", "/dev/zero", "x.png"]])
def test_dev_zero_is_refused_unread(capsys, command, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(capsys, *command, "--memory-budget", "32M")
    assert code == 2 and _one_line(err)
    assert "/dev/zero: the record is a device, not a regular file (refused unread)" in err
    assert list(tmp_path.iterdir()) == []


def test_a_record_over_the_size_limit_is_refused_without_reading(tmp_path, capsys, monkeypatch):
    from ghostbusters.game import record

    monkeypatch.setattr(record, "MAX_RECORD_BYTES", 100)
    big = tmp_path / "big.json"
    big.write_text(" " * 1000)
    code, _, err = _run(capsys, "replay", str(big))
    assert code == 2 and _one_line(err) and "1,000 bytes, larger than 100 bytes" in err


@pytest.mark.parametrize("where", ["seed", "turns.pacman", "max_moves"])
def test_integers_of_thousands_of_digits_are_one_line(short_record, tmp_path, capsys, where):
    text = short_record.read_text()
    data = json.loads(text)
    digits = "9" * 5000
    if where == "turns.pacman":
        data["turns"]["pacman"][0] = 0
        raw = json.dumps(data).replace('"pacman": [0', f'"pacman": [{digits}', 1)
    else:
        data[where] = 0
        raw = json.dumps(data).replace(f'"{where}": 0', f'"{where}": {digits}', 1)
    bad = tmp_path / "huge.json"
    bad.write_text(raw)
    code, _, err = _run(capsys, "replay", str(bad))
    assert code == 2 and _one_line(err) and "more than 4,300 digits" in err


def test_a_million_turn_record_with_smoothing_is_refused_by_the_budget(short_record, tmp_path,
                                                                       capsys):
    data = json.loads(short_record.read_text())
    turns = 100_000  # the same refusal as 1,000,000 turns, at a tenth of the reading time
    data["turns"]["pacman"] = [data["turns"]["pacman"][0]] * turns
    data["turns"]["readings"] = [data["turns"]["readings"][0]] * turns
    del data["truth"]
    long = tmp_path / "long.json"
    long.write_text(json.dumps(data))
    code, out, err = _run(capsys, "replay", str(long), "--smooth", "--viterbi",
                          "--memory-budget", "512M")
    assert code == 2 and _one_line(err) and out == ""
    assert "smoothing + Viterbi of 100,000 turns" in err and "--memory-budget" in err


# -- numeric options ----------------------------------------------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["grade", "x.py", "--timeout", "inf"], "finite"),
    (["grade", "x.py", "--timeout", "1e308"], "at most 86400"),
    (["grade", "x.py", "--timeout", "nan"], "finite"),
    (["play", "--zoom", "inf"], "finite"),
    (["snapshot", "--zoom", "inf", "x.png"], "finite"),
    (["snapshot", "--zoom", "1e308", "x.png"], "at most 100"),
    (["play", "--fps", "1e300"], "at most 1000"),
    (["run", "--seed", "1" * 5000], "not a whole number"),
    (["run", "--seed", str(2**64)], "fit 64 bits"),
    (["run", "--games", "100000000"], "between 1 and 10,000,000"),
    (["run", "--max-moves", "-5"], "at least 1"),
    (["grade", "--calibrate", "q4:1", "--runs", "1" + "0" * 30], "between 10 and 1,000,000"),
    (["grade", "--calibrate", "q4:1", "--runs", "nan"], "not a whole number"),
])
def test_numeric_options_refuse_non_finite_and_absurd_values(capsys, argv, words):
    _argparse_refuses(capsys, argv, words)


@pytest.mark.parametrize("spec", ["sonar:7", "sonar:width=7", "colour:1"])
def test_a_bare_sensor_value_is_its_first_parameter(capsys, spec):
    assert _run(capsys, "run", "--sensor", spec, "--max-moves", "5")[0] == 0


@pytest.mark.parametrize("argv, words", [
    (["--sensor", "sonar:q=1"], "sensor 'sonar' has no parameter q: it takes width"),
    (["--ghosts", "random:0.5"], "ghost model 'random' takes no bare value (0.5): it takes no parameters"),
])
def test_a_wrong_parameter_names_the_ones_the_model_takes(capsys, argv, words):
    code, _, err = _run(capsys, "run", *argv)
    assert code == 2 and _one_line(err) and words in err


# -- the memory budget --------------------------------------------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["run", "--layout", "open:2000x2000"], "open:2000x2000: the board's tables would need"),
    (["run", "-i", "joint:10000000"], "--inference joint:10000000 with 4 ghost(s)"),
    (["run", "-i", "particle:10000000", "--layout", "open:200x200:64"], "particle:10000000"),
    (["compare", "-i", "particle:10000000", "-n", "1", "-w", "1"], "particle:10000000"),
    (["play", "-i", "joint:10000000", "--agent", "greedy"], "joint:10000000"),
])
def test_work_over_the_budget_is_refused_before_it_starts(capsys, argv, words):
    code, out, err = _run(capsys, *argv, "--memory-budget", "1G")
    assert code == 2 and _one_line(err) and out == ""
    assert words in err and "over --memory-budget 1.0 GiB" in err


def test_the_budget_also_goes_before_the_command(capsys):
    code, _, err = _run(capsys, "--memory-budget", "64M", "run", "--layout", "open:1000x1000")
    assert code == 2 and "over --memory-budget 64.0 MiB" in err


def test_the_default_budget_is_half_the_available_memory(monkeypatch):
    monkeypatch.setattr(budget, "available_memory", lambda: 8 * 1024**3)
    budget.set_budget(None)
    assert budget.get_budget() == 4 * 1024**3
    with pytest.raises(GhostbustersError, match="half the memory available"):
        budget.require(5 * 1024**3, "this")


@pytest.mark.parametrize("text, size", [("4G", 4 * 1024**3), ("512M", 512 * 1024**2),
                                        ("1.5GiB", int(1.5 * 1024**3)), ("2097152", 2 * 1024**2)])
def test_sizes_parse(text, size):
    assert budget.parse_size(text) == size


@pytest.mark.parametrize("text", ["lots", "-4G", "1K", "inf", "4Q"])
def test_bad_sizes_are_one_line(capsys, text):
    code, _, err = _run(capsys, "run", f"--memory-budget={text}")
    assert code == 2 and _one_line(err) and "--memory-budget" in err


def test_a_memory_error_anywhere_is_one_line_exit_2(capsys, monkeypatch):
    import ghostbusters.cli as cli

    def starving(args):
        raise MemoryError

    monkeypatch.setattr(cli, "cmd_layouts", starving)
    code, _, err = _run(capsys, "layouts")
    assert code == 2 and _one_line(err) and "out of memory" in err


def test_workers_are_capped_at_the_cpu_count(capsys, monkeypatch):
    from ghostbusters.commands import compare as commands

    monkeypatch.setattr(commands.os, "cpu_count", lambda: 2)
    assert commands.parse_workers("32") == 2
    assert "capped at 2" in capsys.readouterr().err
    assert commands.parse_workers("32", force=True) == 32
    with pytest.raises(GhostbustersError, match="at most 256"):
        commands.parse_workers("100000", force=True)


# -- the command line ---------------------------------------------------------------------------

def test_bare_command_prints_the_help(capsys):
    code, out, _ = _run(capsys)
    assert code == 2 and "usage: ghostbusters" in out and "COMMAND" in out


def test_version(capsys):
    from ghostbusters import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"ghostbusters {__version__}"


def test_help_shows_defaults_descriptions_and_choices():
    proc = subprocess.run([sys.executable, "-m", "ghostbusters", "run", "-h"], capture_output=True,
                          text=True)
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    assert "default: 500" in text or "(default 500)" in text
    assert "multinomial, systematic, stratified, residual" in text
    for command in ("layouts", "bench"):
        out = subprocess.run([sys.executable, "-m", "ghostbusters", command, "-h"],
                             capture_output=True, text=True).stdout
        assert len(out.split("\n\n")) >= 3  # usage, a description, the options


def test_q_means_quiet_everywhere():
    from ghostbusters.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, command in sub.choices.items():
        for action in command._actions:
            if "-q" in action.option_strings:
                assert action.dest == "quiet", name


@pytest.mark.parametrize("edit, words", [
    (lambda d: d["turns"]["readings"][1].__setitem__(0, -1), "turns.readings[1][0] = -1 is not a"),
    (lambda d: d["turns"]["readings"][1].__setitem__(0, True), "turns.readings[1][0] must be a whole"),
    (lambda d: d["turns"]["readings"][2].__setitem__(1, 3.0), "turns.readings[2][1] must be a whole"),
    (lambda d: d["turns"]["readings"].__setitem__(1, [1]), "turns.readings[1] has 1 entries"),
    (lambda d: d["turns"]["pacman"].__setitem__(2, False), "'turns.pacman' must hold whole numbers"),
    (lambda d: d["turns"]["pacman"].__setitem__(2, 2**70), "turns.pacman[2] = 4611686018427387904"),
    (lambda d: d["truth"]["ghosts"][3].__setitem__(0, -5), "truth.ghosts[3][0] = -5 is not a cell"),
    (lambda d: d["truth"]["ghosts"][3].__setitem__(0, None), "truth.ghosts[3][0] must be a whole"),
])
def test_the_vectorised_record_reader_names_the_first_bad_entry(short_record, tmp_path, capsys,
                                                                 edit, words):
    data = json.loads(short_record.read_text())
    edit(data)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    code, _, err = _run(capsys, "replay", str(bad))
    assert code == 2 and _one_line(err) and words in err, err


# -- issue 22: one reader of every number and spec value ----------------------------------------

def _commands(tmp_path, short_record, spec: str) -> dict[str, list[str]]:
    """Every command that takes --inference, each headless, each with its own outputs."""
    return {"run": ["run", "-i", spec, "--max-moves", "3"],
            "snapshot": ["snapshot", "-i", spec, str(tmp_path / "x.png")],
            "play": ["play", "-i", spec, "--agent", "greedy", "--max-moves", "3",
                     "--record", str(tmp_path / "o.gif")],
            "compare": ["compare", "-i", spec, "-n", "1", "-w", "1"],
            "replay": ["replay", str(short_record), "-i", spec]}


@pytest.mark.parametrize("value, words", [
    ("nan", "inference 'particle:nan': 'nan' must be a finite number"),
    ("inf", "inference 'particle:inf': 'inf' must be a finite number"),
    ("true", "particles must be a whole number 1..10,000,000, got 'true'"),
    ("9" * 36, f"inference 'particle:{'9' * 36}': '{'9' * 36}' does not fit 64 bits"),
])
def test_a_bad_particle_count_is_refused_the_same_by_every_command(capsys, tmp_path, short_record,
                                                                  value, words):
    """snapshot and play once raised ValueError from int() (display/live.py)."""
    for name, argv in _commands(tmp_path, short_record, f"particle:{value}").items():
        code, _, err = _run(capsys, *argv)
        assert (code, err) == (2, f"ghostbusters: error: {words}\n"), name
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("option, spec, key", [
    ("--ghosts", "clockwise:p=0.5,p=0.6", "p"),
    ("--sensor", "sonar:width=3,width=5", "width"),
    ("--inference", "particle:particles=5,particles=6", "particles"),
    ("--inference", "particle:300,particles=5", "particles"),
])
def test_a_key_given_twice_is_refused_in_every_spec(capsys, option, spec, key):
    code, out, err = _run(capsys, "run", option, spec, "--max-moves", "3")
    assert code == 2 and _one_line(err) and out == ""
    assert err.endswith(f"'{spec}': {key} is given twice\n")


@pytest.mark.parametrize("argv", [
    ["run", "-i", "particle:" + "9" * 5000],
    ["run", "-i", "particle:particles=" + "9" * 5000],
    ["run", "--ghosts", "clockwise:p=0." + "5" * 5000 + "x"],
    ["run", "--sensor", "sonar:" + "7" * 5000],
    ["run", "--layout", "open:" + "9" * 5000 + "x3"],
])
def test_long_values_are_elided_in_refusals(capsys, argv):
    code, _, err = _run(capsys, *argv)
    assert code == 2 and _one_line(err) and len(err) < 400
    assert "characters)" in err and "9" * 100 not in err and "5" * 100 not in err


def test_a_long_option_value_is_elided_too(capsys):
    _argparse_refuses(capsys, ["run", "--seed", "1" * 5000],
                      "'111111111111...11111111 (5,000 characters)' is not a whole number")


def test_a_spec_value_past_the_digit_limit_is_not_read_as_infinity(capsys):
    code, _, err = _run(capsys, "run", "-i", "particle:" + "9" * 5000)
    assert code == 2 and "more than 4,300 digits" in err and "got inf" not in err


@pytest.mark.parametrize("command", [["replay"], ["snapshot", "--replay"], ["play", "--replay"]])
def test_a_record_parameter_beyond_any_float_is_one_line(short_record, tmp_path, capsys, command):
    """10**400 passed the type check and raised OverflowError in math.isfinite."""
    data = json.loads(short_record.read_text())
    data["ghosts"][0]["params"]["p"] = 0
    bad = tmp_path / "huge.json"
    bad.write_text(json.dumps(data).replace('"p": 0}', '"p": 1' + "0" * 400 + "}", 1))
    argv = [*command, str(bad)] + ([str(tmp_path / "x.png")] if command[0] == "snapshot" else [])
    code, _, err = _run(capsys, *argv)
    assert (code, err) == (2, f"ghostbusters: error: {bad}: bad game record: ghosts[0].params.p = "
                              "100000000000...00000000 (401 characters) must be a finite number\n")


@pytest.mark.parametrize("fps, words", [("1e-320", "too small to compute with"),
                                        ("0.001", "at least 0.01 and at most 1000"),
                                        ("0", "at least 0.01")])
def test_fps_too_small_for_a_gif_is_refused(capsys, tmp_path, fps, words):
    """--fps 1e-320 made 1000 / fps infinite: an OverflowError and no GIF."""
    _argparse_refuses(capsys, ["play", "--agent", "greedy", "--fps", fps,
                               "--record", str(tmp_path / "o.gif")], words)
    assert list(tmp_path.iterdir()) == []


def test_argparse_errors_elide_long_values(capsys):
    _argparse_refuses(capsys, ["run", "--plots", "p" * 5000],
                      "unrecognized arguments: --plots pppppppppppp...pppppppp (5,000 characters)")


def test_an_argparse_error_is_one_line_with_a_hint_not_the_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--seed", "x"])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err == ("ghostbusters run: error: argument --seed: 'x' is not a whole number "
                   "(see 'ghostbusters run -h')\n")
