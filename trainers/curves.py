"""Learning curves of run directories: per-operator (Algorithm 2) and chained success against
frames, one line per run. Used by ``notebooks/runs.ipynb`` and ``bench/learning/plot_curves.py``."""
from __future__ import annotations

from pathlib import Path

import pandas as pd


def load_run(run_dir: Path) -> pd.DataFrame:
    """``metrics.csv`` (long form) as one row per logged frame count, one column per metric."""
    long = pd.read_csv(Path(run_dir) / "metrics.csv")
    return long.pivot_table(index="frames", columns="metric", values="value", aggfunc="last")


def plot_success(runs: dict[str, Path], title: str = "", x: str = "frames"):
    """One panel per operator evaluated alone in any run, and one for the chained task, against
    ``x``: ``frames`` (thousands) or ``minutes`` of training (:func:`wall_seconds`: what a wall-time
    bar reads, so runs on machines of different speed part where their frames would not)."""
    import matplotlib.pyplot as plt
    if x not in ("frames", "minutes"):
        raise ValueError(f"x={x!r}: choose frames or minutes")
    frames = {label: load_run(d) for label, d in runs.items()}
    ops = sorted({c.split("/")[-1] for df in frames.values() for c in df.columns if c.startswith("eval/success/")})
    panels = [*(f"eval/success/{o}" for o in ops), "eval/chained_success"]
    fig, axes = plt.subplots(1, len(panels), figsize=(2.6 * len(panels), 2.8), sharey=True, squeeze=False)
    for ax, col in zip(axes[0], panels):
        for i, (label, df) in enumerate(frames.items()):       # one colour per run in every panel
            if col in df:
                s = df[col].dropna()
                at = s.index / 1000 if x == "frames" else wall_seconds(df).reindex(s.index, method="ffill") / 60
                ax.plot(at, s.values, marker="o", markersize=3, label=label, color=f"C{i}")
        ax.set_title("chained" if col == "eval/chained_success" else col.split("/")[-1] + " alone", fontsize=9)
        ax.set_xlabel("k frames" if x == "frames" else "minutes of training", fontsize=8)
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success")
    axes[0][-1].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def wall_seconds(df: pd.DataFrame) -> pd.Series:
    """Seconds of training (updates and in-training evaluation included) up to each logged frame
    count, summed from each batch's ``frames_per_s``: a resumed run's restarts cost nothing."""
    fps = df["frames_per_s"].dropna()
    frames = pd.Series(fps.index, index=fps.index)
    return (frames.diff().fillna(frames.iloc[0]) / fps).cumsum()


def frames_to(df: pd.DataFrame, metric: str, level: float = 0.9, min_trials: int = 0) -> float:
    """The first logged frame count where ``metric`` reached ``level``; NaN where it never did.
    ``min_trials``: only points resting on at least that many Algorithm 2 trials count (an
    operator's trials begin only where the operators before it handed it their effects, so a
    point can be one lucky trial of three); metrics without a trial count are not filtered."""
    s = df[metric].dropna() if metric in df else pd.Series(dtype=float)
    trials = metric.replace("/success/", "/trials/")
    if min_trials and trials != metric and trials in df:
        s = s[df[trials].reindex(s.index).fillna(0) >= min_trials]
    reached = s.index[s.values >= level]
    return float(reached[0]) if len(reached) else float("nan")


def seed_runs(records: Path, experiment: str) -> dict[str, dict[int, Path]]:
    """Recorded runs of one experiment over seeds, by ``<scheduler> <algo>`` then seed: the
    directories named ``<experiment>-<scheduler>-<algo>-s<seed>`` exactly (a run with other
    overrides is another recipe)."""
    groups: dict[str, dict[int, Path]] = {}
    for d in sorted(Path(records).glob(f"{experiment}-*-*-s*")):
        parts = d.name[len(experiment) + 1:].split("-")
        if len(parts) == 3 and parts[2][1:].isdigit() and (d / "metrics.csv").exists():
            groups.setdefault(f"{parts[0]} {parts[1]}", {})[int(parts[2][1:])] = d
    return groups


def frames_to_table(groups: dict[str, dict[int, Path]], metrics: list[str], level: float = 0.9,
                    min_trials: int = 0) -> pd.DataFrame:
    """Per group and metric: frames (and training seconds) to ``level``, the mean over seeds, each
    seed's frames, and how many of the seeds reached it. A seed that never reached it (or never
    began a trial of it) counts at its last logged frames, its budget, so where ``reached`` is
    short of all seeds the mean is a lower bound, not a mean over the lucky seeds.
    ``min_trials``: as in :func:`frames_to`."""
    rows = []
    for group, seeds in groups.items():
        runs = {s: load_run(d) for s, d in sorted(seeds.items())}
        for metric in metrics:
            if not any(metric in df for df in runs.values()):
                continue        # never evaluated (flat SAC has no operator heads): not a "never reached"
            frames = {s: frames_to(df, metric, level, min_trials) for s, df in runs.items()}
            bounded = {s: f if pd.notna(f) else float(runs[s].index.max()) for s, f in frames.items()}   # its budget
            wall = {s: wall_seconds(df).asof(bounded[s]) for s, df in runs.items()}
            reached = [f for f in frames.values() if pd.notna(f)]
            rows.append({"group": group, "metric": metric.split("/")[-1], "reached": f"{len(reached)}/{len(frames)}",
                         "censored": len(frames) - len(reached),
                         "mean_frames": pd.Series(list(bounded.values())).mean(),
                         "mean_wall_s": pd.Series(list(wall.values())).mean(),
                         "frames_per_seed": " ".join(f"s{s}:{f:.0f}" if pd.notna(f) else f"s{s}:never"
                                                     for s, f in frames.items())})
    return pd.DataFrame(rows)


def operator_runs(groups: dict[str, dict[int, Path]], until: float | None = None) -> pd.DataFrame:
    """Operator runs started per 1000 training frames (up to ``until``), per group (the mean over
    seeds) and operator: where a scheduler spends its frames. A batch that started no run of an
    operator logs none, so this sums over the run's frames rather than averaging logged batches."""
    rows = {}
    for group, seeds in groups.items():
        per_seed = []
        for d in seeds.values():
            df = load_run(d)
            df = df if until is None else df[df.index <= until]
            per_seed.append(df.filter(like="train/runs/").sum() / df.index.max() * 1000)
        rows[group] = pd.concat(per_seed, axis=1).fillna(0.0).mean(axis=1)
    table = pd.DataFrame(rows).T.fillna(0.0)
    table.columns = [c.split("/")[-1] for c in table.columns]
    return table


def frames_change(table: pd.DataFrame, base: str, other: str, column: str = "mean_frames") -> pd.DataFrame:
    """``base`` against ``other`` per metric of a :func:`frames_to_table` table: the change in mean
    frames (or ``column``) to the level, the paper's "-68 %". Where only ``other`` has seeds that
    never reached it the true change is at most the one shown ("<="), where only ``base`` has, at
    least (">="); where both have, the sign is unknown."""
    t = table.set_index(["metric", "group"])
    if base not in t.index.get_level_values("group") or other not in t.index.get_level_values("group"):
        return pd.DataFrame()
    b, o = t.xs(base, level="group"), t.xs(other, level="group")
    metrics = b.index.intersection(o.index, sort=False)
    b, o = b.loc[metrics], o.loc[metrics]

    def change(m):
        if b.censored[m] and o.censored[m]:
            return "n/a (neither reached it on every seed)"
        sign = "<= " if o.censored[m] else ">= " if b.censored[m] else ""
        return f"{sign}{b[column][m] / o[column][m] - 1:+.0%}"
    return pd.DataFrame({base: b[column], f"{base} reached": b.reached, other: o[column],
                         f"{other} reached": o.reached, "change": [change(m) for m in metrics]}, index=metrics)


def plot_over_seeds(groups: dict[str, dict[int, Path]], metrics: list[str], title: str = ""):
    """One panel per metric: each group's mean over its seeds against frames, the band its lowest
    and highest seed."""
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(metrics), figsize=(3 * len(metrics), 2.9), sharey=True, squeeze=False)
    for i, (group, seeds) in enumerate(groups.items()):
        runs = [load_run(d) for _, d in sorted(seeds.items())]
        for ax, metric in zip(axes[0], metrics):
            logged = [df[metric].dropna() for df in runs if metric in df]
            if not logged or all(c.empty for c in logged):
                continue        # no seed of this group evaluates it (flat SAC: no operator heads)
            curves = pd.concat(logged, axis=1).sort_index()     # seeds evaluated at different frames: one x axis
            x = curves.index / 1000
            ax.plot(x, curves.mean(axis=1), marker="o", markersize=2.5, color=f"C{i}",
                    label=f"{group} ({curves.shape[1]} seeds)")
            ax.fill_between(x, curves.min(axis=1), curves.max(axis=1), color=f"C{i}", alpha=0.15)
    for ax, metric in zip(axes[0], metrics):
        name = metric.split("/")[-1]
        ax.set_title("chained" if name == "chained_success" else f"{name} alone", fontsize=9)
        ax.set_xlabel("k frames", fontsize=8)
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success (mean; band: min-max over seeds)", fontsize=8)
    axes[0][-1].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
