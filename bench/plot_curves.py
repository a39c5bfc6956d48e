"""Success against frames for several runs in one PNG (trainers.curves, as notebooks/runs.ipynb).

    python bench/plot_curves.py --out bench/figures/stack.png --title STACK \
        "demo-guided SAC-X=runs/bench_chained/stack_demos" "SAC-X=runs/bench_chained/stack_sacx"
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from trainers.curves import plot_success  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default="")
    ap.add_argument("runs", nargs="+", help="label=run_dir")
    args = ap.parse_args()
    runs = dict(r.split("=", 1) for r in args.runs)
    fig = plot_success({label: Path(d) for label, d in runs.items()}, args.title)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"figure={args.out}")


if __name__ == "__main__":
    main()
