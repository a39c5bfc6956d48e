"""Success against frames (or ``x=minutes`` of training) for several runs in one PNG (trainers.curves,
as notebooks/runs.ipynb).

    python bench/learning/plot_curves.py out=bench/figures/stack.png title=STACK \
        "curves.demo-guided SAC-X=runs/bench_chained/stack_demos" "curves.SAC-X=runs/bench_chained/stack_sacx"

One curve per ``curves.<label>=<run_dir>`` (a run directory or its record in ``bench/runs/``).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from bench.common import options  # noqa: E402
from trainers.curves import plot_success  # noqa: E402


def main():
    args = options(__doc__, {"out": None, "title": "", "curves": {}, "x": "frames"})
    if args.out is None or not args.curves:
        raise SystemExit("out=<file.png> and at least one curves.<label>=<run_dir> are required")
    fig = plot_success({label: Path(d) for label, d in args.curves.items()}, args.title, args.x)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"figure={args.out}")


if __name__ == "__main__":
    main()
