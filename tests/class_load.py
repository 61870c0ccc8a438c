"""A classroom under load: many websocket clients in one process against a real server process.

Used by tests/test_web_load.py (small, in CI) and run by hand for the figures in
docs/classroom.md::

    GB_LOAD_CLIENTS=200 GB_LOAD_MOVES=12 python tests/class_load.py

- :func:`start_class` -- ``ghostbusters serve --class NAME`` on a free port, in its own
  process; the student and instructor URLs it printed.
- :func:`play` -- one student: joins with the class's code, makes ``moves`` moves (arrow
  keys), each answered by a ``state`` message (the latency is from the key sent to the state
  received), to the end of the game (the server's ``--max-moves``).
- :func:`garbage`, :func:`flood`, :func:`drop_mid_move` -- the clients that misbehave.
- :func:`proc_stats` -- the server's CPU seconds and peak RSS, from ``/proc/PID``.
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MOVES = ("up", "down", "left", "right")
_URL = re.compile(r"(http://\S+)")


@dataclass
class ClassServer:
    proc: subprocess.Popen
    student_url: str  # http://host:port/?join=CODE
    instructor_url: str  # http://host:port/class/instructor#TOKEN

    @property
    def base(self) -> str:
        return self.student_url.split("/?", 1)[0]

    @property
    def ws_url(self) -> str:
        code = self.student_url.split("join=", 1)[1]
        return self.base.replace("http://", "ws://") + f"/ws?join={code}"

    @property
    def token(self) -> str:
        return self.instructor_url.split("#", 1)[1]

    def get(self, path: str, token: str | None = None) -> tuple[int, dict]:
        request = urllib.request.Request(self.base + path,
                                         headers={"X-Class-Token": self.token if token is None else token})
        try:
            with urllib.request.urlopen(request, timeout=30) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as exc:
            return exc.code, json.loads(exc.read() or b"{}")

    def post(self, path: str, body: dict, token: str | None = None) -> tuple[int, dict]:
        request = urllib.request.Request(self.base + path, data=json.dumps(body).encode(),
                                         method="POST",
                                         headers={"X-Class-Token": self.token if token is None else token,
                                                  "Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(request, timeout=60) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as exc:
            return exc.code, json.loads(exc.read() or b"{}")

    def kill(self, sig: int = signal.SIGKILL) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, sig)
        self.proc.wait(timeout=30)


def start_class(name: str, class_dir: Path, *extra: str, max_moves: int = 10,
                seed: int = 7) -> ClassServer:
    """A server of class ``name`` on a free port (the caller kills it)."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "SDL_VIDEODRIVER": "dummy",
           "SDL_AUDIODRIVER": "dummy", "PYGAME_HIDE_SUPPORT_PROMPT": "1"}
    argv = [sys.executable, "-m", "ghostbusters", "serve", "--class", name, "--class-dir",
            str(class_dir), "--port", "0", "--seed", str(seed), "--max-moves", str(max_moves),
            *extra]
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    urls: list[str] = []
    deadline = time.monotonic() + 120
    while len(urls) < 2 and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        urls += _URL.findall(line)
    if len(urls) < 2:
        proc.kill()
        raise RuntimeError(f"the server did not start: {proc.stderr.read()[-2000:]}")
    student = next(u for u in urls if "join=" in u)
    instructor = next(u for u in urls if "/class/instructor#" in u)
    return ClassServer(proc, student, instructor)


@dataclass
class Player:
    """What one student client saw."""

    name: str
    latencies: list[float] = field(default_factory=list)
    answered: int = 0
    sent: int = 0
    over: bool = False
    result: dict | None = None
    closed: str = ""


async def _state(ws) -> dict:
    """The next ``state`` message (frames and other kinds skipped)."""
    while True:
        message = await ws.recv()
        if isinstance(message, str):
            data = json.loads(message)
            if data["kind"] == "state":
                return data
            if data["kind"] == "bye":
                raise ConnectionError(data["reason"])


def _connect(url: str):
    from websockets.asyncio.client import connect

    return connect(url, max_size=2**22, open_timeout=120, close_timeout=5, ping_interval=None)


async def play(url: str, name: str, moves: int, seed: int = 0, finish: bool = True) -> Player:
    """A student: hello, then ``moves`` key presses (an arrow, then Space: a turn standing
    still, so every other press is a turn even against a wall), and on to the game's end if
    ``finish`` (the server's ``--max-moves``)."""
    player = Player(name)
    async with _connect(url) as ws:
        await ws.send(json.dumps({"kind": "hello", "token": None, "name": name}))
        state = await _state(ws)
        for i in range(4 * moves if finish else moves):
            if state["over"] or i >= moves and not finish:
                break
            key = MOVES[(seed + i * 7 + i * i) % 4] if i % 2 == 0 else "space"
            t0 = time.perf_counter()
            await ws.send(json.dumps({"kind": "key", "name": key, "char": "", "shift": False}))
            player.sent += 1
            state = await _state(ws)
            player.latencies.append(time.perf_counter() - t0)
            player.answered += 1
        player.over, player.result = bool(state["over"]), state["result"]
    return player


async def garbage(url: str) -> str:
    """Sends what is not the protocol; the close reason the server gave."""
    async with _connect(url) as ws:
        await ws.send(json.dumps({"kind": "hello", "token": None, "name": "garbage"}))
        await _state(ws)
        await ws.send("{not json at all")
        try:
            while True:
                await ws.recv()
        except Exception:  # noqa: BLE001 - the close is what we wait for
            return ws.close_reason or ""


async def flood(url: str, count: int = 250, within: float = 90.0) -> str:
    """Sends ``count`` moves as fast as it can, then reads: the close reason if the server
    closed the connection, ``"all answered"`` if it answered every one (a server slower than
    the rate limit consumes a flood no faster than its limit)."""
    async with _connect(url) as ws:
        await ws.send(json.dumps({"kind": "hello", "token": None, "name": "flood"}))
        await _state(ws)
        key = json.dumps({"kind": "key", "name": "left", "char": "", "shift": False})

        async def go() -> str:
            for _ in range(count):
                await ws.send(key)
            for _ in range(count):
                await _state(ws)
            return "all answered"

        try:
            return await asyncio.wait_for(go(), within)
        except asyncio.TimeoutError:
            return "timed out"
        except Exception:  # noqa: BLE001 - the close is what we wait for
            return ws.close_reason or ""


async def drop_mid_move(url: str) -> None:
    """Sends a move and goes away before its answer."""
    async with _connect(url) as ws:
        await ws.send(json.dumps({"kind": "hello", "token": None, "name": "dropper"}))
        await _state(ws)
        await ws.send(json.dumps({"kind": "key", "name": "up", "char": "", "shift": False}))
    # the with-block closed the connection with the move unanswered


def proc_stats(pid: int) -> dict:
    """The process's CPU seconds (user + system) and peak resident memory (MiB), from /proc."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    ticks = os.sysconf("SC_CLK_TCK")
    cpu = (int(fields[11]) + int(fields[12])) / ticks
    with open(f"/proc/{pid}/status") as f:
        status = dict(line.split(":", 1) for line in f if ":" in line)
    return {"cpu_s": cpu, "peak_rss_mib": int(status["VmHWM"].split()[0]) / 1024,
            "rss_mib": int(status["VmRSS"].split()[0]) / 1024}


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")


async def crowd(url: str, clients: int, moves: int, misbehave: bool = True) -> dict:
    """``clients`` students at once (and the misbehaving ones, if asked); what they saw."""
    tasks = [play(url, f"s{i:03d}", moves, seed=i) for i in range(clients)]
    bad = [garbage(url), flood(url), drop_mid_move(url)] if misbehave else []
    t0 = time.perf_counter()
    out = await asyncio.gather(*tasks, *bad)
    return {"players": out[:clients], "bad": out[clients:], "seconds": time.perf_counter() - t0}


def main() -> int:
    import tempfile

    clients = int(os.environ.get("GB_LOAD_CLIENTS", "200"))
    moves = int(os.environ.get("GB_LOAD_MOVES", "12"))
    with tempfile.TemporaryDirectory() as folder:
        server = start_class("load", Path(folder), "--max-sessions", str(clients + 10),
                             max_moves=moves)
        try:
            load0 = os.getloadavg()
            before = proc_stats(server.proc.pid)
            seen = asyncio.run(crowd(server.ws_url, clients, moves))
            after = proc_stats(server.proc.pid)
            load1 = os.getloadavg()
            status, live = server.get("/class/state")
        finally:
            server.kill(signal.SIGTERM)
    players = seen["players"]
    latencies = [x for p in players for x in p.latencies]
    print(f"clients {clients}, moves each {moves}, in {seen['seconds']:.1f} s wall")
    print(f"moves sent {sum(p.sent for p in players)}, answered {sum(p.answered for p in players)}; "
          f"games over {sum(p.over for p in players)}, stored {len(live['results'])} "
          f"(instructor page {status})")
    print(f"latency per move: p50 {1000 * percentile(latencies, .5):.0f} ms, "
          f"p99 {1000 * percentile(latencies, .99):.0f} ms, max {1000 * max(latencies):.0f} ms")
    print(f"server CPU {after['cpu_s'] - before['cpu_s']:.1f} s during the run "
          f"({after['cpu_s']:.1f} s in all); peak RSS {after['peak_rss_mib']:.0f} MiB")
    print(f"misbehaving clients closed with: {seen['bad'][0]!r}, {seen['bad'][1]!r}")
    print(f"load average before {load0[0]:.2f}, after {load1[0]:.2f} ({os.cpu_count()} cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
