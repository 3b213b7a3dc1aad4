r"""Compare two benchmark runs cell by cell: the same seeds under two settings.

Pairs every (algorithm, seed) cell that both output folders finished, prints
what the cells' recorded settings (and CPUs) differ in, and per algorithm each
seed's exit / crash / missed-exit / timeout shares in both runs, the paired
difference of the exit share with a 95 % Student's t interval over the seeds,
and the same pooled over every paired cell::

    python benchmarks/compare_runs.py results/quick results/quick_masked
    python benchmarks/compare_runs.py results/quick results/quick_masked \\
        --algos PAH-MLGAT PAH-GAT

With ``--base-algo``, every row of the variant run is paired with that one row
of the base run instead: the rows against each other, from one folder or
from runs made apart::

    python benchmarks/compare_runs.py results/paper_dnn results/paper_mlgat \\
        --base-algo PAH-DNN
    python benchmarks/compare_runs.py results/quick results/quick \\
        --base-algo Rule-based
"""

from __future__ import annotations

import argparse

from hierarchical_agents.benchmark.compare import compare_runs, read_run, to_markdown


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base", help="output folder of the run without the setting")
    parser.add_argument("variant", help="output folder of the run with it")
    parser.add_argument(
        "--algos", nargs="+", help="algorithms to compare (default: all in both)"
    )
    parser.add_argument(
        "--base-algo",
        metavar="ALGO",
        help="pair every variant row with this row of the base run (default: "
        "each row with the same row)",
    )
    args = parser.parse_args()
    try:
        base, variant = read_run(args.base), read_run(args.variant)
        rows = compare_runs(base, variant, args.algos, args.base_algo)
    except ValueError as error:
        parser.error(str(error))
    print(to_markdown(rows, args.base, args.variant), end="")


if __name__ == "__main__":
    main()
