"""The report on synthetic run records: its numbers against rliable's and by hand, its listing of
unfinished and corrupt runs. No training: records are written with gcrl_bench.run.records."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from conftest import says
from rliable import library, metrics

from gcrl_bench.baselines.agents.her import HER
from gcrl_bench.board.leaderboard import reference_runs
from gcrl_bench.cli.main import main
from gcrl_bench.report import scoring
from gcrl_bench.report.document import final_success, load_results, write_report
from gcrl_bench.report.scoring import aggregate_scores
from gcrl_bench.report.tables import ranked
from gcrl_bench.run.records import FORMAT, RecordError, RunFolder, write_json

REPS = 200  # bootstrap resamples: enough to compare numbers, fast
AGENTS = ("her", "mher-n3", "br-mher-n3")
TASKS = ("FetchReach", "GridEmpty25")
SEEDS = (111, 222, 333)
# final success per (agent, task), one value per seed
SUCCESS = {
    ("her", "FetchReach"): (0.5, 0.6, 0.7),
    ("her", "GridEmpty25"): (0.1, 0.3, 0.2),
    ("mher-n3", "FetchReach"): (0.8, 0.9, 0.7),
    ("mher-n3", "GridEmpty25"): (0.4, 0.4, 0.5),
    ("br-mher-n3", "FetchReach"): (1.0, 0.9, 1.0),
    ("br-mher-n3", "GridEmpty25"): (0.6, 0.8, 0.7),
}
BUDGET = {
    "name": "smoke",
    "epochs": 2,
    "cycles_per_epoch": 2,
    "episodes_per_cycle": 2,
    "batches_per_cycle": 2,
    "test_episodes": 2,
    "max_random_episodes": 2,
}


def bias(value: float) -> dict:
    return {
        f"{m}{a}{g}": (abs(value) if a else value) * (2 if m == "tsb" else 1)
        for m in ("isb", "tsb")
        for a in ("", "_abs")
        for g in ("", "_success", "_failure")
    }


def write_run(
    root, task, agent, seed, curve, with_bias=True, finished=True, budget=BUDGET
) -> RunFolder:
    """A run's records as gcrl_bench.run.runner writes them, with `curve` its success per epoch."""
    folder = RunFolder(root, task, agent, seed)
    write_json(
        folder.config,
        {
            "agent": agent.split("-n")[0],
            "label": agent,
            "task": task,
            "seed": seed,
            "budget": budget,
            "config": {},
            "versions": {},
        },
    )
    epochs = [
        {
            "epoch": i + 1,
            "success_rate": s,
            "env_steps": 100 * (i + 1),
            "updates": 4 * (i + 1),
            "wall_time": 1.0 + i,
            "bias": bias(-0.5 * (i + 1)) if with_bias else {},
            "train": {},
        }
        for i, s in enumerate(curve)
    ]
    folder.write_epochs(epochs)
    if finished:
        last = epochs[-1]
        write_json(
            folder.final,
            {
                "success_rate": last["success_rate"],
                "bias": last["bias"],
                "epochs": len(epochs),
                "env_steps": last["env_steps"],
                "updates": last["updates"],
                "wall_time": last["wall_time"],
                "success_curve": curve,
            },
        )
    return folder


def write_suite(root, success=SUCCESS, no_bias=(), budget=BUDGET) -> None:
    write_json(root / "gcrl-bench.json", {"format": FORMAT, "written_by": "test"})
    for (agent, task), values in success.items():
        for seed, value in zip(SEEDS[: len(values)], values, strict=True):
            curve = [value / 2, value]
            write_run(root, task, agent, seed, curve, agent not in no_bias, budget=budget)


def row(text: str, *cells: str) -> str:
    """The table row of a report that starts with these cells."""
    start = "| " + " | ".join(cells) + " |"
    found = [line for line in text.splitlines() if line.startswith(start)]
    assert len(found) == 1, f"no one row starts {start!r}"
    return found[0]


def scores(agent: str) -> np.ndarray:
    """The (runs, tasks) array of an agent, tasks sorted as the report sorts them."""
    return np.array([[SUCCESS[(agent, t)][i] for t in sorted(TASKS)] for i in range(len(SEEDS))])


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    root = tmp_path_factory.mktemp("results")
    write_suite(root)
    return root, write_report(root, reps=REPS)


def rliable_iqm(x: np.ndarray) -> tuple[float, np.ndarray]:
    """IQM and its 95% CI straight from rliable, seeded as the report seeds it."""
    np.random.seed(scoring.BOOTSTRAP_SEED)  # rliable 1.2.0 draws from the global generator
    with warnings.catch_warnings():  # arch deprecates the random_state rliable hands it
        warnings.simplefilter("ignore", FutureWarning)
        point, interval = library.get_interval_estimates(
            {"a": x},
            lambda s: np.array([metrics.aggregate_iqm(s)]),
            reps=REPS,
            random_state=np.random.RandomState(scoring.BOOTSTRAP_SEED),
        )
    return float(point["a"][0]), interval["a"][:, 0]


def test_iqm_and_ci_are_rliables(suite):
    root, report = suite
    table = scoring.final_scores(final_success(load_results(root).runs))
    assert table.tasks == sorted(TASKS) and table.left_out == []
    points, intervals = scoring.aggregate_intervals(table.scores, reps=REPS)
    text = report.read_text()
    for agent in AGENTS:
        np.testing.assert_array_equal(table.scores[agent], scores(agent))
        iqm, ci = rliable_iqm(scores(agent))
        assert points[agent][0] == pytest.approx(iqm)
        np.testing.assert_allclose(intervals[agent][:, 0], ci)
        # smoke is track smoke's budget, ranked by mean success over the epochs; the final
        # success's IQM is the aggregates' last column
        aggregates = text[text.index("## Aggregates") :]
        line = next(x for x in aggregates.splitlines() if f"| {agent} | 3x2 |" in x)
        assert line.endswith(f"| {iqm:.2f} [{ci[0]:.2f}, {ci[1]:.2f}] |")
        # and the other aggregates are rliable's point estimates
        x = scores(agent)
        assert points[agent][1:] == pytest.approx(
            [
                metrics.aggregate_mean(x),
                metrics.aggregate_median(x),
                metrics.aggregate_optimality_gap(x),
            ]
        )


def test_ranked_by_iqm(suite):
    text = suite[1].read_text()
    assert (
        text.index("| 1 | br-mher-n3 |") < text.index("| 2 | mher-n3 |") < text.index("| 3 | her |")
    )


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_an_iqm_tie_is_broken_by_the_mean_whatever_the_rounding(dtype):
    # 4 runs x 1 task, IQM the mean of the middle two: 0.15 for both; means 0.325 and 0.15.
    # As float32 k/120 the two IQMs came out 0.15000000224 and 0.15000000596, and Q ranked first.
    p = np.array([[0], [12], [24], [120]]) / 120
    q = np.array([[0], [0], [36], [36]]) / 120
    points = {
        name: aggregate_scores(x.astype(dtype).astype(float)) for name, x in (("Q", q), ("P", p))
    }
    assert ranked(["Q", "P"], points) == ["P", "Q"]
    assert ranked(["b", "a"], {"b": points["P"], "a": points["P"]}) == ["a", "b"]
    # a tie across a rounding boundary is a tie too
    assert ranked(["A", "B"], {"A": [0.1234565000001, 0.5], "B": [0.1234564999999, 0.9]}) == [
        "B",
        "A",
    ]


def test_per_task_mean_and_t_interval_by_hand(suite):
    # her on FetchReach: 0.5, 0.6, 0.7 -> mean 0.6, s = 0.1, t(0.975, 2) = 4.3027
    half = 4.302652729911275 * 0.1 / math.sqrt(3)
    interval = scoring.seed_interval([0.5, 0.6, 0.7])
    assert interval.mean == pytest.approx(0.6)
    assert (interval.low, interval.high) == pytest.approx((0.6 - half, 0.6 + half))
    assert scoring.seed_interval([0.9, 1.0, 1.0]).high == 1.0  # clipped to a success rate's range
    one = scoring.seed_interval([0.4])
    assert one.mean == 0.4 and math.isnan(one.low)
    text = suite[1].read_text()
    # the ranked score first (mean success over the two epochs: 0.75 of the final), then final
    assert row(text, "FetchReach", "her", "3", "0.45 [0.26, 0.64]", "0.60 [0.35, 0.85]")
    assert row(text, "GridEmpty25", "mher-n3", "3", "0.33 [0.22, 0.43]", "0.43 [0.29, 0.58]")


def test_report_has_every_row_and_plot(suite):
    root, report = suite
    assert report == root / "report.md"
    text = report.read_text()
    for agent, task in SUCCESS:
        assert f"| {task} | {agent} | 3 |" in text
    # final ISB/TSB: the last epoch's bias(-1.0): ISB -1, |ISB| 1, TSB -2, |TSB| 2
    assert row(text, "FetchReach", "her", "3").endswith(
        "| 0.60 [0.35, 0.85] | -1.00 | 1.00 | -2.00 | 2.00 | 2 | 200 | 0.0 |"
    )
    for name in (
        "aggregates",
        "profiles",
        "improvement",
        "curves_FetchReach",
        "curves_GridEmpty25",
    ):
        assert (root / "plots" / f"{name}.png").stat().st_size > 1000
        assert f"(plots/{name}.png)" in text
    # BR-MHER is the reference where there is one: P(X > BR-MHER) for every other X
    assert "## Probability of improvement over br-mher-n3" in text
    assert "| her | br-mher-n3 |" in text and "| mher-n3 | br-mher-n3 |" in text


def test_same_records_same_intervals(suite, tmp_path):
    root, report = suite
    state = np.random.get_state()
    x = {"a": scores("her")}
    first = scoring.aggregate_intervals(x, reps=REPS)
    second = scoring.aggregate_intervals(x, reps=REPS)
    np.testing.assert_array_equal(first[1]["a"], second[1]["a"])
    after = np.random.get_state()
    assert state[0] == after[0] and np.array_equal(state[1], after[1]) and state[2:] == after[2:]
    write_suite(tmp_path)
    first = write_report(tmp_path, reps=REPS, draw=False).read_text()
    assert write_report(tmp_path, reps=REPS, draw=False).read_text() == first
    rows = lambda text: [line for line in text.splitlines() if line.startswith("|")]  # noqa: E731
    assert rows(first) == rows(report.read_text())  # another folder, drawn: the same numbers


QUICK = {**BUDGET, "name": "quick", "epochs": 5, "cycles_per_epoch": 5, "episodes_per_cycle": 12}
QUICK |= {"batches_per_cycle": 40, "test_episodes": 30, "max_random_episodes": None}


def test_the_report_ranks_by_the_score_of_the_track_its_budget_is(tmp_path):
    # the same records under the quick budget: ranked by mean success over the epochs, as the
    # quick track and the board are, final success beside it
    quick = tmp_path / "quick"
    # her learns late (0.2 then 1.0), mher early (0.9 then 0.9): final success ranks her first,
    # mean success over the epochs mher
    success = {("her", "FetchReach"): (1.0, 1.0), ("mher-n3", "FetchReach"): (0.9, 0.9)}
    write_json(quick / "gcrl-bench.json", {"format": FORMAT, "written_by": "test"})
    for seed in SEEDS[:2]:
        write_run(quick, "FetchReach", "her", seed, [0.2, 1.0], budget=QUICK)
        write_run(quick, "FetchReach", "mher-n3", seed, [0.9, 0.9], budget=QUICK)
    text = write_report(quick, reps=REPS, draw=False).read_text()
    assert "Ranked by mean success over the epochs" in text and "track quick" in text
    assert row(text, "1", "mher-n3", "2x1", "0.90 [0.90, 0.90]")  # the quick track's score ranks
    assert row(text, "2", "her", "2x1", "0.60 [0.60, 0.60]").endswith(
        "| 1.00 [1.00, 1.00] |"
    )  # final beside
    assert row(text, "FetchReach", "her", "2", "0.60 [0.60, 0.60]", "1.00 [1.00, 1.00]")

    # a budget no track has (the paper budget cut to 20 epochs): final success ranks
    other = tmp_path / "other"
    paper20 = {**QUICK, "name": "paper", "epochs": 20, "cycles_per_epoch": None}
    paper20 |= {"test_episodes": 120}
    write_suite(other, success, budget=paper20)
    text = write_report(other, reps=REPS, draw=False).read_text()
    assert "Ranked by final success" in text and "no track's" in text
    assert row(text, "1", "her", "2x1", "1.00 [1.00, 1.00]")
    assert "**final success [95% CI]** (ranks)" in text


def test_the_comparisons_take_a_reference_agent(tmp_path):
    write_suite(tmp_path)
    text = write_report(tmp_path, reps=REPS, draw=False, reference="her").read_text()
    assert "## Probability of improvement over her" in text
    assert "| br-mher-n3 | her |" in text and "| mher-n3 | her |" in text
    # an agent's name finds its label; a name of no agent here says which there are
    text = write_report(tmp_path, reps=REPS, draw=False, reference="mher").read_text()
    assert "## Probability of improvement over mher-n3" in text
    with pytest.raises(ValueError) as error:
        write_report(tmp_path, reps=REPS, draw=False, reference="sac")
    says(str(error.value), "--reference sac", "br-mher-n3, her, mher-n3", "give one of its agents")
    # without BR-MHER, the first of the study's agents present
    write_suite(tmp_path / "no-br", {k: v for k, v in SUCCESS.items() if k[0] != "br-mher-n3"})
    text = write_report(tmp_path / "no-br", reps=REPS, draw=False).read_text()
    assert "## Probability of improvement over her" in text


def test_a_plugin_alone_is_compared_with_the_boards_reference_runs(tmp_path):
    # a plug-in's quick-track runs, alone in their folder: P(plug-in > BR-MHER) from the
    # board's BR-MHER runs of the quick track (this checkout's leaderboard/)
    write_json(tmp_path / "gcrl-bench.json", {"format": FORMAT, "written_by": "test"})
    for task in ("FetchReach", "SawyerReachXYZ"):
        for seed in SEEDS[:2]:
            write_run(tmp_path, task, "my_agent.Mine", seed, [1.0] * 5, budget=QUICK)
    text = write_report(tmp_path, reps=REPS, draw=False, board=reference_runs).read_text()
    improvement = text[text.index("## Probability of improvement") :]
    assert "over br-mher-n3 (board)" in improvement and "track quick" in improvement
    # always at full success beats BR-MHER's runs on every task but ties on FetchReach's best
    line = row(improvement, "my_agent.Mine", "br-mher-n3 (board)")
    assert 0.5 < float(line.split("|")[3]) <= 1.0


def test_improvement_probability_is_rliables():
    rng = np.random.default_rng(0)
    for n_x, n_y in ((3, 3), (5, 2)):
        x = rng.integers(0, 4, (n_x, 3)) / 4  # ties on purpose
        y = rng.integers(0, 4, (n_y, 3)) / 4
        assert scoring.improvement_probability(x, y) == pytest.approx(
            metrics.probability_of_improvement(x, y)
        )
    assert scoring.improvement_probability(x, x) == 0.5


def test_the_report_says_how_the_runs_were_made_one_row_per_setup(tmp_path):
    machine = {
        "versions": {"gcrl-bench": "0.1.0", "torch": "2.13.0+cpu", "numpy": "2.4.6"},
        "code": {"commit": "0123456789abcdef" * 2 + "01234567", "modified": True},
        "torch_threads": 2,
        "cpu": {"model": "AMD EPYC", "kernels": "AVX2"},
    }
    plugin = {"agent_code": {"agent": "mine:Agent", "sha256": "ab" * 32, "distribution": None}}
    for seed in (1, 2, 3, 4):
        folder = write_run(tmp_path, "FetchReach", "her", seed, [0.5])
        if seed != 3:  # the third is an older run that recorded none of it
            resumed = {"earlier_setups": [{"epochs": 1, **machine}]} if seed == 2 else {}
            mine = plugin if seed == 4 else {}  # as if a plug-in's
            config = json.loads(folder.config.read_text())
            write_json(folder.config, {**config, **machine, **resumed, **mine})
    text = write_report(tmp_path, reps=REPS, draw=False).read_text()
    section = text[text.index("## How the runs were made") : text.index("## Unfinished runs")]
    says(section, "4 setups", "config.json")
    rows = [line for line in section.splitlines() if line.startswith("| ")][1:]
    same = "gcrl-bench 0.1.0 at 0123456789ab with changes | numpy 2.4.6, torch 2.13.0\\+cpu | 2 "
    same += "| AMD EPYC \\(AVX2 kernels\\)"
    mine = same.replace(" |", f"; agent mine:Agent \\(SHA-256 {'ab' * 6}\\) |", 1)
    assert rows == [
        f"| 1 | {same} | none |",
        f"| 1 | {same} | after epoch 1 |",
        "| 1 | not recorded | not recorded | not recorded | not recorded | none |",
        f"| 1 | {mine} | none |",
    ]


def test_unfinished_run_is_listed_not_scored(tmp_path):
    write_suite(tmp_path)
    write_run(tmp_path, "FetchReach", "her", 444, [0.9], finished=False)
    results = load_results(tmp_path)
    assert [(u.task, u.agent, u.seed) for u in results.unfinished] == [("FetchReach", "her", 444)]
    assert all(r.seed != 444 for r in results.runs)
    text = write_report(tmp_path, reps=REPS, draw=False).read_text()
    unfinished = text[text.index("## Unfinished runs") :]
    assert "| FetchReach | her | 444 | 1 of 2 epochs |" in unfinished
    assert row(text, "FetchReach", "her", "3")  # still three seeds


def test_a_failed_run_is_listed_with_its_error_until_it_is_retried(tmp_path, capsys, monkeypatch):
    out = tmp_path / "results"
    argv = ["run", "--agent", "her", "--task", "FetchReach", "--budget", "smoke", "--seed", "1"]
    argv += ["--set", "epochs=1", "--out", str(out)]
    with monkeypatch.context() as patch:  # a failure inside the run, after its config is written
        patch.setattr(HER, "train", lambda self, batches: 1 / 0)
        assert main(argv) == 1
    error = "ZeroDivisionError: division by zero"
    text = (out / "report.md").read_text()
    assert "0 finished runs (0 agents x 0 tasks), 1 unfinished (1 failed)" in text
    assert f"| FetchReach | her | 1 | 0 of 1 epochs; failed: {error}" in text
    folder = RunFolder(out, "FetchReach", "her", 1)
    assert main(argv) == 0
    folder.error.write_text("RuntimeError: from an earlier attempt\n")
    assert main(argv) == 0  # finished already: a skip, and the stale error goes
    assert not folder.error.exists()
    capsys.readouterr()


def test_a_corrupt_run_is_listed_with_its_problem_and_the_others_are_reported(tmp_path):
    write_suite(tmp_path)
    final = RunFolder(tmp_path, "GridEmpty25", "mher-n3", 222).final
    cases = [
        ('{"success_rate": 0.4, "epo', ("unreadable record",)),
        # json.dump never writes NaN here (allow_nan=False): it is an edit, refused as one
        (
            '{"success_rate": NaN, "epochs": 2, "env_steps": 200, "updates": 8, '
            '"success_curve": [0.2, NaN]}',
            ("unreadable record", "NaN", "delete the run's folder and rerun"),
        ),
        (
            '{"success_rate": null, "epochs": 2, "env_steps": 200, "updates": 8, '
            '"success_curve": [0.2, 0.4]}',
            ("success_rate is None", "epochs.json gives 0.4", "delete the run's folder and rerun"),
        ),
    ]
    for text, problem in cases:
        final.write_text(text)
        results = load_results(tmp_path)
        assert [(b.task, b.agent, b.seed) for b in results.bad] == [("GridEmpty25", "mher-n3", 222)]
        says(results.bad[0].problem, str(final), *problem)
        assert len(results.runs) == 17  # every other run is scored
        report = write_report(tmp_path, reps=REPS, draw=False).read_text()
        assert "17 finished runs (3 agents x 2 tasks), 0 unfinished, 1 with bad records" in report
        assert "| 0.45 [" in row(report, "GridEmpty25", "mher-n3", "2")  # the two good seeds
        bad = report[report.index("## Runs with bad records") :]
        assert f"| GridEmpty25 | mher-n3 | 222 | {final}: " in bad


def test_missing_task_single_agent_and_no_bias(tmp_path):
    success = {k: v for k, v in SUCCESS.items() if k != ("her", "GridEmpty25")}
    write_suite(tmp_path, success, no_bias=("mher-n3",))
    text = write_report(tmp_path, reps=REPS, draw=False).read_text()
    left_out = next(line for line in text.splitlines() if "no finished run" in line)
    says(left_out, "GridEmpty25", "her")  # the task left out, and whose run it lacks
    says(text, "every agent has: FetchReach")  # what is scored instead
    assert row(text, "GridEmpty25", "mher-n3", "3").endswith(
        "| n/a | n/a | n/a | n/a | 2 | 200 | 0.0 |"
    )
    # seeds missing on one task leave those runs out of the arrays, and say so
    table = scoring.final_scores({("A", "x"): {1: 0.1, 2: 0.2}, ("B", "x"): {1: 0.3}})
    assert table.seeds == {"x": [1]} and table.scores["x"].shape == (1, 2)
    assert table.left_out == ["x on A: seed(s) 2, not run on every other task"]

    single = tmp_path / "single"
    write_suite(single, {("her", "FetchReach"): (0.5,)})
    text = write_report(single, reps=REPS, draw=False).read_text()
    assert row(text, "FetchReach", "her", "1", "0.38 [n/a]", "0.50 [n/a]")
    assert row(text, "1", "her", "1x1", "0.38 [n/a]")
    # alone, and no board of track smoke: says why there is no comparison, and what would do
    improvement = text[text.index("## Probability of improvement") :]
    says(improvement, "None: ", "her", "only agent")  # why there is none
    says(improvement, "--reference", "gcrl-bench run --agent br-mher")  # what would give one


def test_records_no_run_writes_are_bad_records(tmp_path):
    odd = {
        "budget name": (
            lambda run: run.config,
            ["budget", "name"],
            5,
            ("budget", "'name': 5", "not a named budget"),
        ),
        "epoch rate": (
            lambda run: run.epochs,
            ["epochs", 0, "success_rate"],
            -3,
            ("epoch 1", "success_rate -3", "rate in [0, 1]"),
        ),
        "wall time": (
            lambda run: run.epochs,
            ["epochs", 1, "wall_time"],
            -6.0,
            ("epoch 2", "wall_time -6.0", "time in seconds"),
        ),
        "train": (
            lambda run: run.epochs,
            ["epochs", 0, "train"],
            [1.0],
            ("epoch 1", "train [1.0]", "dict of numbers"),
        ),
    }
    for path_of, keys, value, problem in odd.values():
        run = write_run(tmp_path, "FetchReach", "her", 111, [0.5, 0.5])
        record = json.loads(path_of(run).read_text())
        *parents, last = keys
        inner = record
        for key in parents:
            inner = inner[key]
        inner[last] = value
        write_json(path_of(run), record)
        if last == "success_rate":  # final.json's curve agrees, as an edit of both would
            final = json.loads(run.final.read_text())
            final["success_curve"][0] = value
            write_json(run.final, final)
        (bad,) = load_results(tmp_path).bad
        says(bad.problem, *problem)


def test_a_marker_of_another_format_names_it_as_written(tmp_path):
    (tmp_path / "gcrl-bench.json").write_text('{"format": "1"}')
    with pytest.raises(RecordError) as error:
        write_report(tmp_path)
    says(str(error.value), "format '1'", "handles format 1", "the gcrl-bench version that wrote it")


def test_not_a_results_folder(tmp_path):
    with pytest.raises(RecordError, match="not a results folder"):
        write_report(tmp_path / "nothing")


def test_another_tools_runs_folder_is_not_reported_on(tmp_path):
    (tmp_path / "runs" / "Dec21_host").mkdir(parents=True)  # a TensorBoard SummaryWriter's
    with pytest.raises(RecordError, match="not a results folder"):
        write_report(tmp_path)
    assert not (tmp_path / "report.md").exists()


def test_an_agent_keeps_its_colour_and_marker_in_every_plot():
    from gcrl_bench.report.plots import BUILTIN_STYLES, agent_styles

    report = agent_styles(["br-mher-n3", "her", "my_agent.Mine"])
    board = agent_styles(["her", "mher-n3", "br-mher-n3", "wgcsl", "my_agent.Mine"])
    assert report["her"] == board["her"] == BUILTIN_STYLES["her"]  # a built-in: its own
    assert report["br-mher-n3"] == board["br-mher-n3"] == BUILTIN_STYLES["br-mher"]
    assert report["my_agent.Mine"] == board["my_agent.Mine"]  # another: chosen from its name
    assert report["my_agent.Mine"] not in BUILTIN_STYLES.values()
    many = agent_styles(["mher-n3", "mher-n5", "her@quick", "her@paper", *"abcdef"])
    assert len(set(many.values())) == len(many)  # no two alike while styles last


def test_run_refuses_a_reference_it_could_not_compare_with_before_training(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", "--agent", "her", "--task", "FetchReach", "--budget", "smoke"]
    assert main([*argv, "--reference", "brmher", "--out", str(out)]) == 2
    assert "--reference brmher" in capsys.readouterr().err and not out.exists()
