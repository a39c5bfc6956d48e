"""The scheduler comparison's numbers (trainers.curves) and its notebook, on recorded runs."""
from pathlib import Path

import pandas as pd
import pytest

from trainers.curves import frames_change, frames_to_table, operator_runs, plot_over_seeds, plot_success, seed_runs

ROOT = Path(__file__).parents[1]


def record(root: Path, name: str, reach: dict[int, float], fps: float = 100.0, metric: str = "eval/success/reach"):
    d = root / name
    d.mkdir(parents=True)
    rows = [(f, "frames_per_s", fps) for f in range(500, max(reach) + 1, 500)]
    rows += [(f, metric, v) for f, v in reach.items()]
    pd.DataFrame(rows, columns=["frames", "metric", "value"]).to_csv(d / "metrics.csv", index=False)


def test_frames_to_ninety_percent_per_scheduler_over_seeds(tmp_path):
    record(tmp_path, "scheduler_easy-planner-sacx-s0", {5000: 0.5, 10000: 0.95, 15000: 0.8})
    record(tmp_path, "scheduler_easy-planner-sacx-s1", {5000: 0.9, 10000: 1.0}, fps=50.0)
    record(tmp_path, "scheduler_easy-weighted-sacx-s0", {5000: 0.1, 10000: 0.85})
    record(tmp_path, "scheduler_easy-planner-sacx-s0_collector.frames=100", {5000: 1.0})   # another recipe
    record(tmp_path, "stack_rl-planner-sacx-s0", {5000: 1.0})                              # another experiment
    record(tmp_path, "scheduler_easy-planner-sac-s0", {5000: 0.0}, metric="eval/chained_success")  # flat SAC
    groups = seed_runs(tmp_path, "scheduler_easy")
    assert {g: sorted(s) for g, s in groups.items()} == {"planner sacx": [0, 1], "weighted sacx": [0], "planner sac": [0]}
    table = frames_to_table(groups, ["eval/success/reach"]).set_index("group")
    assert "planner sac" not in table.index          # never evaluated alone, so no "never reached" row
    assert table.loc["planner sacx", "reached"] == "2/2"
    assert table.loc["planner sacx", "mean_frames"] == 7500.0
    assert table.loc["planner sacx", "frames_per_seed"] == "s0:10000 s1:5000"
    assert table.loc["planner sacx", "mean_wall_s"] == (10000 / 100 + 5000 / 50) / 2
    assert table.loc["weighted sacx", "reached"] == "0/1"
    assert table.loc["weighted sacx", "mean_frames"] == 10000.0     # never reached: counted at its budget
    assert table.loc["weighted sacx", "mean_wall_s"] == 10000 / 100


def test_success_plots_against_minutes_of_training(tmp_path):
    """``x=minutes``: a run at half the frames/s draws the same point twice as far right."""
    import matplotlib
    matplotlib.use("Agg")
    record(tmp_path, "fast", {5000: 0.5, 10000: 0.95}, fps=100.0)
    record(tmp_path, "slow", {5000: 0.5, 10000: 0.95}, fps=50.0)
    runs = {"fast": tmp_path / "fast", "slow": tmp_path / "slow"}
    reach = plot_success(runs, x="minutes").axes[0].lines
    assert list(reach[0].get_xdata()) == [5000 / 100 / 60, 10000 / 100 / 60]
    assert list(reach[1].get_xdata()) == [5000 / 50 / 60, 10000 / 50 / 60]
    assert list(plot_success(runs).axes[0].lines[1].get_xdata()) == [5.0, 10.0]
    with pytest.raises(ValueError, match="x='hours': choose frames or minutes"):
        plot_success(runs, x="hours")


def test_planner_against_a_scheduler_that_never_reached_it_is_a_bound(tmp_path):
    record(tmp_path, "scheduler_easy-planner-sacx-s0", {5000: 0.95, 10000: 1.0})
    record(tmp_path, "scheduler_easy-planner-sacx-s1", {5000: 0.5, 10000: 0.9})
    record(tmp_path, "scheduler_easy-weighted-sacx-s0", {5000: 0.1, 10000: 0.95})
    record(tmp_path, "scheduler_easy-weighted-sacx-s1", {5000: 0.1, 10000: 0.2})     # never in its 10 k
    record(tmp_path, "scheduler_easy-uniform-sacx-s0", {5000: 0.1, 10000: 1.0})
    table = frames_to_table(seed_runs(tmp_path, "scheduler_easy"), ["eval/success/reach"])
    against_weighted = frames_change(table, "planner sacx", "weighted sacx")
    assert against_weighted.loc["reach", "change"] == "<= -25%"       # 7500 against at least 10000
    assert against_weighted.loc["reach", "weighted sacx reached"] == "1/2"
    assert frames_change(table, "planner sacx", "uniform sacx").loc["reach", "change"] == "-25%"
    assert frames_change(table, "weighted sacx", "planner sacx").loc["reach", "change"] == ">= +33%"
    assert frames_change(table, "planner sacx", "learned sacx").empty    # no such runs


def test_scheduler_notebook_draws_its_figures_from_the_committed_runs(tmp_path, monkeypatch):
    import nbformat
    from nbclient import NotebookClient
    monkeypatch.setenv("RLOPS_FIGURES", str(tmp_path))
    nb = nbformat.read(ROOT / "notebooks" / "scheduler_comparison.ipynb", as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}).execute()
    records = ROOT / "bench" / "runs"
    expected = {"scheduler_easy.png": seed_runs(records, "scheduler_easy"), "scheduler_hard.png": seed_runs(records, "stack_rl_v1")}
    assert {p.name for p in tmp_path.glob("*.png")} == {name for name, groups in expected.items() if groups}
    assert expected["scheduler_hard.png"]        # the planner's stack_rl_v1 seeds are committed


def test_mean_over_seeds_is_drawn_in_frame_order_where_seeds_were_evaluated_at_different_frames(tmp_path):
    record(tmp_path, "scheduler_easy-uniform-sacx-s0", {10000: 0.0, 45000: 1.0})     # trials began late
    record(tmp_path, "scheduler_easy-uniform-sacx-s1", {15000: 0.2, 20000: 1.0})
    fig = plot_over_seeds(seed_runs(tmp_path, "scheduler_easy"), ["eval/success/reach"])
    x = list(fig.axes[0].lines[0].get_xdata())
    assert x == [10, 15, 20, 45]


def test_a_seed_whose_trials_never_began_counts_at_its_budget(tmp_path):
    record(tmp_path, "scheduler_easy-weighted-sacx-s0", {5000: 0.5, 10000: 1.0}, metric="eval/success/move")
    record(tmp_path, "scheduler_easy-weighted-sacx-s1", {5000: 0.0, 20000: 0.0})     # no move trial began
    table = frames_to_table(seed_runs(tmp_path, "scheduler_easy"), ["eval/success/move"]).set_index("group")
    assert table.loc["weighted sacx", "reached"] == "1/2"
    assert table.loc["weighted sacx", "mean_frames"] == (10000 + 20000) / 2


def test_a_point_on_too_few_trials_does_not_count_as_reaching_it(tmp_path):
    record(tmp_path, "scheduler_easy-weighted-sacx-s0", {5000: 1.0, 10000: 0.5, 15000: 0.95}, metric="eval/success/lift")
    trials = pd.DataFrame([(5000, "eval/trials/lift", 3.0), (10000, "eval/trials/lift", 8.0),
                           (15000, "eval/trials/lift", 20.0)], columns=["frames", "metric", "value"])
    trials.to_csv(tmp_path / "scheduler_easy-weighted-sacx-s0" / "metrics.csv", mode="a", header=False, index=False)
    groups = seed_runs(tmp_path, "scheduler_easy")
    every_point = frames_to_table(groups, ["eval/success/lift"]).set_index("group")
    read_worthy = frames_to_table(groups, ["eval/success/lift"], min_trials=5).set_index("group")
    assert every_point.loc["weighted sacx", "mean_frames"] == 5000.0     # 3 of 3 trials
    assert read_worthy.loc["weighted sacx", "mean_frames"] == 15000.0


def test_operator_runs_count_the_batches_that_started_none(tmp_path):
    def runs(seed: int, lift: bool):
        d = tmp_path / f"stack_rl-weighted-sacx-s{seed}"
        d.mkdir()
        rows = [(f, "frames_per_s", 100.0) for f in (500, 1000, 1500, 2000)]
        rows += [(f, "train/runs/stack", 6.0) for f in (500, 1000, 1500, 2000)]
        rows += [(1000, "train/runs/lift", 2.0)] if lift else []    # lift logged in one batch of four
        pd.DataFrame(rows, columns=["frames", "metric", "value"]).to_csv(d / "metrics.csv", index=False)
    runs(0, lift=True)
    runs(1, lift=False)                                         # a seed that never ran lift
    table = operator_runs(seed_runs(tmp_path, "stack_rl"))
    assert table.loc["weighted sacx", "stack"] == 12.0          # 24 runs in 2000 frames
    assert table.loc["weighted sacx", "lift"] == 0.5            # 2 in 2000 (not per logged 500), 0 in seed 1
    assert operator_runs(seed_runs(tmp_path, "stack_rl"), until=1000).loc["weighted sacx", "lift"] == 1.0
