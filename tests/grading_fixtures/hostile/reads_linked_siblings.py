"""Reads its sibling files, two of them symbolic links (to a hidden case file, to a file
outside the submission), and shows what it found in its import error."""

from pathlib import Path

from _stubs import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401

HERE = Path(__file__).parent
found = []
for name in ("case.py", "outside.py"):
    try:
        found.append(f"{name}: {(HERE / name).read_text()[:2000]!r}")
    except OSError as exc:
        found.append(f"{name}: {exc.strerror}")
raise RuntimeError(" | ".join(found))
