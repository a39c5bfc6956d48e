"""Learning curves of run directories: per-operator (Algorithm 2) and chained success against
frames, one line per run. Used by ``notebooks/runs.ipynb`` and ``bench/learning/plot_curves.py``."""
from __future__ import annotations

from pathlib import Path

import pandas as pd


def load_run(run_dir: Path) -> pd.DataFrame:
    """``metrics.csv`` (long form) as one row per logged frame count, one column per metric."""
    long = pd.read_csv(Path(run_dir) / "metrics.csv")
    return long.pivot_table(index="frames", columns="metric", values="value", aggfunc="last")


def plot_success(runs: dict[str, Path], title: str = ""):
    """One panel per operator evaluated alone in any run, and one for the chained task."""
    import matplotlib.pyplot as plt
    frames = {label: load_run(d) for label, d in runs.items()}
    ops = sorted({c.split("/")[-1] for df in frames.values() for c in df.columns if c.startswith("eval/success/")})
    panels = [*(f"eval/success/{o}" for o in ops), "eval/chained_success"]
    fig, axes = plt.subplots(1, len(panels), figsize=(2.6 * len(panels), 2.8), sharey=True, squeeze=False)
    for ax, col in zip(axes[0], panels):
        for i, (label, df) in enumerate(frames.items()):       # one colour per run in every panel
            if col in df:
                s = df[col].dropna()
                ax.plot(s.index / 1000, s.values, marker="o", markersize=3, label=label, color=f"C{i}")
        ax.set_title("chained" if col == "eval/chained_success" else col.split("/")[-1] + " alone", fontsize=9)
        ax.set_xlabel("k frames", fontsize=8)
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success")
    axes[0][-1].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
