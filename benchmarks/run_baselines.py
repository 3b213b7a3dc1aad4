"""Train and test the paper's six algorithms; print Table IV, draw the figures.

    python benchmarks/run_baselines.py --profile {smoke,quick,paper} \
        [--algos ...] [--seeds ...] [--out DIR] [--backend {local,ray}]

Also reachable as ``mixed-autonomy benchmark``. See docs/benchmark.md.
"""

from __future__ import annotations

import sys

from hierarchical_agents.benchmark import main

if __name__ == "__main__":
    sys.exit(main())
