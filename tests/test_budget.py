"""The memory budget's estimates and ``run``'s running summary (constant memory in the games).

The peak resident memory of each kind of work under a small budget: tests/test_budget_rss.py.
"""

from __future__ import annotations

import random
import statistics

import pytest

from ghostbusters import budget
from ghostbusters.cli import main
from ghostbusters.game.loop import GameResult
from ghostbusters.game.summary import RunningSummary, _sqrt_of_fraction


def _result(score: int, moves: int = 10, won: bool = False, **stats: int) -> GameResult:
    return GameResult(seed=0, won=won, score=score, moves=moves, captured=0, ghosts=1,
                      seconds=0.0, stats=stats)


@pytest.mark.parametrize("seed", range(20))
def test_the_running_summary_is_exactly_what_statistics_gives_the_list(seed):
    rng = random.Random(seed)
    scores = [rng.randint(-10**6, 10**6) if seed % 2 else rng.randint(-600, 900)
              for _ in range(rng.randint(1, 400))]
    moves = [rng.randint(1, 300) for _ in scores]
    summary = RunningSummary()
    for s, m in zip(scores, moves):
        summary.add(_result(s, m, won=s > 0))
    assert summary.games == len(scores) and summary.wins == sum(s > 0 for s in scores)
    assert summary.score_mean == statistics.fmean(scores)  # the same float, not just close
    assert summary.score_sd == statistics.pstdev(scores)
    assert summary.moves_mean == statistics.fmean(moves)
    assert (summary.score_min, summary.score_max) == (min(scores), max(scores))


@pytest.mark.parametrize("num, den", [(0, 1), (1, 1), (2, 1), (9, 400), (10**40 + 1, 3),
                                      (1, 10**30), (7, 49)])
def test_the_square_root_of_a_fraction_is_correctly_rounded(num, den):
    from fractions import Fraction

    root = _sqrt_of_fraction(num, den)
    # The float nearest the true root: its square is on the right side of the neighbours'.
    exact = Fraction(num, den)
    import math

    below, above = math.nextafter(root, -math.inf), math.nextafter(root, math.inf)
    mid_low, mid_high = (Fraction(below) + Fraction(root)) / 2, (Fraction(root) + Fraction(above)) / 2
    assert (root == 0 and num == 0) or mid_low**2 <= exact <= mid_high**2


def test_the_counters_keep_their_first_order_and_sum():
    summary = RunningSummary()
    for r in [_result(1, resets=2), _result(2, other=1), _result(3, resets=1)]:
        summary.add(r)
    assert list(summary.counters.items()) == [("resets", 3), ("other", 1)]


def test_run_prints_the_same_summary_as_from_every_result(capsys):
    assert main(["run", "-n", "12", "--max-moves", "40", "--seed", "5"]) == 0
    out = capsys.readouterr().out
    scores = [int(line.split("score")[1].split()[0]) for line in out.splitlines()
              if line.startswith("game ")]
    assert len(scores) == 12
    assert (f"mean {statistics.fmean(scores):.1f}  sd {statistics.pstdev(scores):.1f}  "
            f"min {min(scores)}  max {max(scores)}") in out


def test_exact_joint_is_sized_by_its_real_working_set():
    # open:6x6:4 (36 cells, 4 ghosts): the issue measured 1.44 GB where 80 MB was estimated.
    need = budget.inference_bytes("exact-joint", 36, 4)
    assert 1.3e9 < need < 2e9


def test_workers_are_counted(capsys):
    code = main(["compare", "-n", "1", "-w", "8", "--force-workers", "-i", "exact",
                 "--memory-budget", "300M"])
    err = capsys.readouterr().err
    assert code == 2 and "in each of 8 workers" in err and "over --memory-budget 300.0 MiB" in err
    assert budget.workers_bytes(1) == 0 and budget.workers_bytes(4) == 4 * budget.WORKER_BYTES


def test_the_bust_advisors_table_is_counted(capsys):
    """1,024 cells: the advisor's table is 44 MiB (its arrays' bytes), which a 64 MiB budget
    leaves no room for beside the process (uncounted, the command ran)."""
    import numpy as np

    from ghostbusters.game.bust_advisor import BustAdvisor, advisor_rows
    from ghostbusters.world import World

    world = World.from_spec("open:32x32", "random", "colour", num_ghosts=1)
    advisor = BustAdvisor()
    advisor.start_batch(world.board, world.ghost_models, world.sensor)
    n, readings = world.board.n, world.sensor.readings_on(world.board)
    table = sum(a.nbytes for a in advisor._every) + n * n * np.dtype(np.int32).itemsize
    assert budget.advisor_bytes(advisor_rows(n), n, readings) == table == 44 * 1024**2
    assert advisor_rows(4096) == 512 and advisor_rows(100) == 100
    code = main(["compare", "--bust", "-l", "open:32x32", "-n", "1", "--memory-budget", "64M"])
    err = capsys.readouterr().err
    assert code == 2 and "the advisor's tables" in err and "over --memory-budget 64.0 MiB" in err
    assert budget.PROCESS_BYTES + table > 64 * 1024**2 > budget.PROCESS_BYTES + table // 4


# -- recordings: streamed, the same bytes --------------------------------------------------------

def _frames(kind: str, count: int = 12) -> list:
    import numpy as np

    rng = np.random.default_rng(7)
    base = (rng.integers(0, 4, (30, 40, 3)) * 60).astype(np.uint8)
    if kind == "one":
        return [base]
    if kind == "same":
        return [base] * 4
    frames, cur = [], base
    for k in range(count):
        if kind == "repeats" and k % 3 == 1:
            frames.append(cur.copy())  # a repeat: Pillow folds it into the frame before
            continue
        cur = cur.copy()
        y, x = rng.integers(0, 28), rng.integers(0, 38)
        cur[y:y + 2, x:x + 2] = rng.integers(0, 255, 3)
        frames.append(cur)
    return frames + [frames[-1]] * 2 if kind == "repeats" else frames


def _pillow_gif(frames: list, fps: float) -> bytes:
    """The GIF of every frame kept in memory and saved at once (the recorder before streaming)."""
    import io

    from PIL import Image

    first, *rest = [Image.fromarray(f).quantize(colors=255, dither=0) for f in frames]
    buffer = io.BytesIO()
    first.save(buffer, format="GIF", save_all=True, append_images=rest, loop=0,
               duration=max(20, round(1000 / fps)), disposal=1, optimize=False)
    return buffer.getvalue()


@pytest.mark.parametrize("kind", ["one", "same", "distinct", "repeats"])
def test_a_streamed_gif_has_the_bytes_of_the_whole_list(tmp_path, kind):
    pytest.importorskip("PIL")
    from ghostbusters.display.export import open_recording

    frames = _frames(kind)
    target = tmp_path / "sub" / "r.gif"
    rec = open_recording(target, 4.0)
    for t, f in enumerate(frames):
        rec.add(t, f)
    rec.close()
    assert target.read_bytes() == _pillow_gif(frames, 4.0)
    assert [p.name for p in target.parent.iterdir()] == ["r.gif"]  # no temporary left


def test_a_gif_is_written_as_its_frames_come_beside_the_destination(tmp_path):
    pytest.importorskip("PIL")
    from ghostbusters.display.export import open_recording

    frames = _frames("distinct", 80)
    rec = open_recording(tmp_path / "r.gif", 4.0)
    for t, f in enumerate(frames):
        rec.add(t, f)
    (spool,) = [p for p in tmp_path.iterdir()]  # a hidden folder beside the destination
    assert spool.name.startswith(".r.gif.")
    (partial,) = [f.read_bytes() for f in spool.iterdir()]
    whole = _pillow_gif(frames, 4.0)
    # most frames are on disk already (the last waits, as a repeat would lengthen it; and the
    # file's buffer), and they are the start of the file
    assert len(partial) > len(whole) // 2 and whole.startswith(partial)
    rec.close()
    assert [p.name for p in tmp_path.iterdir()] == ["r.gif"]


def test_an_mp4_is_encoded_beside_the_destination_with_the_same_bytes(tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    import numpy as np

    from ghostbusters.display.export import open_recording

    frames = _frames("distinct")
    rec = open_recording(tmp_path / "v.mp4", 4.0)
    for t, f in enumerate(frames):
        rec.add(t, f)
    assert [p.name[:7] for p in tmp_path.iterdir()] == [".v.mp4."]
    rec.close()
    assert [p.name for p in tmp_path.iterdir()] == ["v.mp4"]
    # the encoder's own file, written anywhere else, is the same bytes
    h, w = frames[0].shape[:2]
    writer = imageio_ffmpeg.write_frames(str(tmp_path / "ref.mp4"), (w, h), fps=4.0,
                                         macro_block_size=1)
    writer.send(None)
    for f in frames:
        writer.send(np.ascontiguousarray(f))
    writer.close()
    assert (tmp_path / "v.mp4").read_bytes() == (tmp_path / "ref.mp4").read_bytes()


def test_a_recording_of_no_frame_is_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch):
    pytest.importorskip("PIL")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--seed", "3", "--max-moves", "8", "--record", "game.json"]) == 0
    capsys.readouterr()
    code = main(["play", "--replay", "game.json", "--record", "r.gif", "--turns", "100:200"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "no frame was recorded (no turn of --turns 100:200 was played)" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["game.json"]


def test_an_abandoned_recording_leaves_no_temporary_folder(tmp_path):
    pytest.importorskip("PIL")
    import gc

    from ghostbusters.display.export import open_recording

    rec = open_recording(tmp_path / "r.gif", 4.0)
    for t, f in enumerate(_frames("distinct")):
        rec.add(t, f)
    assert len(list(tmp_path.iterdir())) == 1  # the hidden folder of the frames so far
    del rec  # a game interrupted (Ctrl-C): the recording is never closed
    gc.collect()
    assert list(tmp_path.iterdir()) == []
