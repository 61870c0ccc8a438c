"""The command line: output, exit codes, and one-line errors (never a traceback)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from ghostbusters.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_run_prints_games_and_a_summary(capsys):
    code, out, err = run(capsys, "run", "--layout", "smallHunt", "--ghosts", "random",
                         "--games", "3", "--seed", "4")
    assert code == 0, err
    assert out.count("\ngame ") + out.startswith("game ") == 3
    for word in ("wins", "score", "mean", "sd", "moves", "time per game", "belief resets"):
        assert word in out
    assert "smallHunt: greedy + exact, 4 random ghost(s), sonar" in out


def test_run_is_deterministic(capsys):
    # The text board shows every reading and the true ghosts each turn, so equal output
    # means equal games (a summary line alone, "lost score -30", would match by chance).
    def games(seed):
        out = run(capsys, "run", "-l", "openHunt", "-n", "2", "--seed", seed, "--agent",
                  "random", "--max-moves", "20", "--text", "--show-ghosts")[1]
        return re.sub(r"[\d.]+ ms", "", out)

    first = games("11")
    assert first.count("readings 1:") == 2 * 21
    assert first == games("11")
    assert first != games("12")


def test_text_mode_draws_the_board(capsys):
    code, out, _ = run(capsys, "run", "-l", "oneHunt", "--text", "--max-moves", "3", "--show-ghosts")
    assert code == 0
    assert out.count("turn ") == 4
    assert "%%%%%%%%%%" in out and "P" in out and "readings 1:" in out


def test_layouts_lists_the_maps(capsys):
    code, out, _ = run(capsys, "layouts")
    assert code == 0
    for line in ("smallHunt  20x8", "bigHunt    27x20"):
        assert line in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "--layout", "nowhere"], "no layout 'nowhere'"),
        (["run", "--ghosts", "zigzag"], "unknown ghost model"),
        (["run", "--sensor", "radar"], "unknown sensor"),
        (["run", "--inference", "magic"], "unknown inference"),
        (["run", "--num-ghosts", "9"], "too many"),
        (["run", "--ghosts", "random;random"], "2 ghost models for 4 ghosts"),
        (["run", "--ghosts", "clockwise:p="], "p must be a number in [0, 1], got ''"),
        (["run", "--ghosts", "clockwise:p=nan"], "'clockwise:p=nan': p: 'nan' must be a finite number"),
        (["run", "--ghosts", ";"], "--ghosts is empty"),
        (["run", "--sensor", "sonar:width=-1"], "width must be a whole number 0..64"),
        (["run", "--sensor", "sonar:width=nan"], "width: 'nan' must be a finite number"),
        (["run", "--sensor", "colour:width=inf"], "width: 'inf' must be a finite number"),
        (["run", "--sensor", "sonar:width=2.5"], "width must be a whole number 0..64"),
        (["run", "--inference", ":Class"], "unknown inference ':Class'"),
        (["run", "--inference", "exact:3"],
         "inference 'exact' takes no bare value (3): it takes no parameters"),
        (["run", "--inference", "student.py"], "name the class, as student.py:ClassName"),
        (["run", "--layout", "open:3x3:0"], "between 1 and 8 ghosts fit"),
        (["run", "--layout", "open:axb"], "bad generated layout"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("argv", [["run", "--games", "0"], ["run", "--seed", "-1"], ["fly"]])
def test_argparse_errors_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_a_bad_map_file_gives_its_position(tmp_path, capsys):
    bad = tmp_path / "bad.lay"
    bad.write_text("%%%%\n%P?%\n%G %\n%%%%\n")
    code, _, err = run(capsys, "run", "--layout", str(bad))
    assert code == 2 and f"{bad}:2:3: unknown character '?'" in err


def test_python_dash_m_and_the_console_script():
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    proc = subprocess.run([sys.executable, "-m", "ghostbusters", "run", "-l", "oneHunt"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0 and "oneHunt: greedy + exact" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "ghostbusters", "run", "-l", "x.lay"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2 and proc.stderr.startswith("ghostbusters: error: ")


def test_bench_runs_and_reports_targets(capsys):
    code, out, _ = run(capsys, "bench", "--quick", "--only", "bigHunt")
    assert code == 0
    assert "exact update, 1 ghost, bigHunt" in out and "target" in out
    # --quick figures are indicative: a verdict marked '~', never a bare yes/NO
    verdicts = [line.split()[-1] for line in out.splitlines() if "bigHunt" in line and "<=" in line]
    assert verdicts and all(v in ("~yes", "~no") for v in verdicts), out
    assert "indicative" in out


def test_bench_with_no_matching_name(capsys):
    code, _, err = run(capsys, "bench", "--only", "no-such-benchmark")
    assert code == 2 and "no benchmark name contains 'no-such-benchmark'" in err


def test_built_in_names_parse_without_reading_the_plug_ins():
    # The registries' entry points (installed packages' metadata) are read only when a name
    # is not built in or the help lists them: not at every command's start-up.
    code = ("from ghostbusters.cli import build_parser\n"
            "from ghostbusters.game.agents import AGENTS\n"
            "from ghostbusters.models.ghosts import GHOST_MODELS\n"
            "build_parser().parse_args(['run', '--agent', 'greedy', '--resampling', 'stratified',"
            " '-g', 'random'])\n"
            "print(AGENTS._plugins is None, GHOST_MODELS._plugins is None)\n"
            "p = build_parser()\n"
            "try:\n"
            "    p.parse_args(['play', '--agent', 'nobody'])\n"
            "except SystemExit:\n"
            "    pass\n"
            "print(AGENTS._plugins is None)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.split() == ["True", "True", "False"], out.stderr
    assert "invalid choice: 'nobody' (choose from 'greedy'," in out.stderr
