"""Regenerate ``bench/results/relief/`` (the committed run of ``path-detail bench``) in one command.

    python bench/relief_bench.py                      # the committed settings: 256², 3 timed frames
    python bench/relief_bench.py --size 512 -o /tmp/b # the command's defaults at 512²

It is ``path-detail bench --size 256 --frames 3 -o bench/results/relief`` on the bundled scenes; run it on
an idle machine (timings are medians, but a busy CPU still shifts every method).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "bench" / "results" / "relief")
    ap.add_argument("scenes", nargs="*")
    args = ap.parse_args()
    cmd = [sys.executable, "-m", "path_detail.cli.main", "bench", *args.scenes, "--size", str(args.size),
           "--frames", str(args.frames), "-o", str(args.output)]
    return subprocess.call(cmd)


if __name__ == "__main__":
    raise SystemExit(main())
