"""``ghostbusters fingerprint``: the command line of :mod:`ghostbusters.experiments.fingerprint`
(a contributor's tool, so it is left out of the command list of ``--help``).

- ``--out FILE.json`` -- fingerprint this checkout and write the hashes.
- ``--against REV`` -- fingerprint REV (a temporary worktree) and this checkout; print the
  table; exit 1 if any output differs, 0 if all are identical.
- ``--compare A.json B.json`` -- the same table for two saved fingerprints.
"""

from __future__ import annotations

import argparse
import sys

from ghostbusters.errors import GhostbustersError
from ghostbusters.files import check_output, write_json


def _progress(line: str) -> None:
    print(f"fingerprint: {line}", file=sys.stderr, flush=True)


def cmd_fingerprint(args: argparse.Namespace) -> int:
    from ghostbusters.experiments import fingerprint as fp

    if args.compare:
        text, code = fp.report(fp.load(args.compare[0]), fp.load(args.compare[1]),
                               args.compare[0], args.compare[1])
        print(text)
        return code
    if args.out:
        check_output(args.out, force=args.force, make_parents=True, what="--out")
    progress = None if args.quiet else _progress
    if args.against:
        theirs, ours = fp.against(args.against, quick=args.quick, progress=progress)
        if args.out:
            write_json(args.out, fp.to_json(ours, args.quick), force=args.force, make_parents=True,
                       what="--out")
        text, code = fp.report(theirs, ours, args.against, "this checkout")
        print(text)
        return code
    if not args.out:
        raise GhostbustersError("give --out FILE.json, --against REV or --compare A.json B.json")
    hashes = fp.fingerprint(quick=args.quick, progress=progress)
    write_json(args.out, fp.to_json(hashes, args.quick), force=args.force, make_parents=True,
               what="--out")
    failed = [name for name, value in hashes.items() if value.startswith(fp.FAILED)]
    for name in failed:
        print(f"{name}: {hashes[name]}", file=sys.stderr)
    print(f"wrote {len(hashes)} output hashes to {args.out}")
    return 1 if failed else 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fingerprint`` (without ``help=``: not listed by ``ghostbusters --help``)."""
    p = sub.add_parser(
        "fingerprint",
        description="Hash every output of a fixed set of workloads (run records, compare JSON "
                    "without timings, replay JSON, snapshot PNGs, vector-env steps with beliefs) "
                    "to check that a change leaves them bit-identical.")
    p.add_argument("--out", metavar="FILE", default=None, help="write this checkout's hashes here")
    p.add_argument("--against", metavar="REV", default=None,
                   help="also fingerprint git revision REV (in a temporary worktree) and print "
                        "which outputs differ: exit 1 if any, 0 if none")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), default=None,
                   help="compare two fingerprint files instead")
    p.add_argument("--quick", action="store_true", help="a reduced set of workloads")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress lines on stderr")
    p.set_defaults(handler=cmd_fingerprint)
