"""``python -m benchmarks.timed <handarm arguments>``: the ``handarm`` command, timed.

Appends ``{"command": ..., "seconds": ...}`` to the file named by ``HANDARM_TIMING_LOG`` (one JSON line per
command) and exits with the command's status: :mod:`benchmarks.pipeline` runs the Makefile's main job through it.
"""

from __future__ import annotations

import json
import os
import sys
import time

from handarm.cli import main
from handarm.fem import solutions

if __name__ == "__main__":
    solutions.enable(True)  # the benchmarks package turns the store off; here HANDARM_CACHE decides
    t0 = time.perf_counter()
    status = main(sys.argv[1:])
    words = [a for a in sys.argv[1:] if not a.startswith(("results/", "core/"))]  # the command and its options
    line = {"command": " ".join(words)[:80], "seconds": time.perf_counter() - t0}
    with open(os.environ["HANDARM_TIMING_LOG"], "a") as fh:
        fh.write(json.dumps(line) + "\n")
    sys.exit(status)
