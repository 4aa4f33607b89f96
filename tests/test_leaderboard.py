"""Leaderboard: submissions bundled and validated (each problem with its path), the built tables."""

import copy
import dataclasses
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from gcrl_bench import leaderboard, submission
from gcrl_bench.budgets import BUDGETS
from gcrl_bench.cli import main
from gcrl_bench.envs import suites
from gcrl_bench.records import RunFolder, open_results, write_json

TASKS = suites()["suite"]
SEEDS = (111, 222, 333, 444, 555)
PAPER = dataclasses.asdict(BUDGETS["paper"])


def synthetic_run(task: str, seed: int, success: float, isb: float | None = 1.0) -> dict:
    """A run entry as `gcrl-bench submit` writes it, at the paper budget (numbers made up)."""
    curve = list(np.linspace(0.0, success, PAPER["epochs"]))
    bias = (
        {} if isb is None else {"isb": isb, "isb_abs": abs(isb), "tsb": -isb, "tsb_abs": abs(isb)}
    )
    return {
        "task": task, "seed": seed, "success_rate": curve[-1], "isb": bias.get("isb"),
        "tsb": bias.get("tsb"), "bias": bias, "success_curve": curve, "epochs": PAPER["epochs"],
        "env_steps": 1000, "updates": 100, "wall_time": 1.0, "budget": dict(PAPER), "n_steps": 3,
        "config": {"n_steps": 3}, "versions": {"gcrl-bench": "0.1.0"},
    }  # fmt: skip


def synthetic_submission(name: str, success, isb: float | None = 1.0) -> dict:
    """success(task index, seed index) -> final success; every suite task, the five study seeds."""
    runs = [
        synthetic_run(task, seed, success(t, s), isb)
        for t, task in enumerate(TASKS)
        for s, seed in enumerate(SEEDS)
    ]
    return {
        "format": 1, "name": name, "agent": "pkg.mod:Agent", "label": "pkg.mod.Agent",
        "authors": ["A. Person"], "link": "https://example.org/paper", "description": "synthetic",
        "created": "2025-01-01T00:00:00+00:00", "runs": runs,
    }  # fmt: skip


@pytest.fixture
def valid():
    return synthetic_submission("good", lambda t, s: 0.1 * (t % 5) + 0.02 * s)


def _messages(document) -> list[str]:
    return [str(p) for p in submission.validate(document)]


def _index(document, task: str, seed: int) -> int:
    return next(i for i, r in enumerate(document["runs"]) if (r["task"], r["seed"]) == (task, seed))


# -- validation ------------------------------------------------------------------------------------
def test_a_complete_paper_budget_submission_is_valid(valid, tmp_path, capsys):
    assert submission.validate(valid) == []
    write_json(tmp_path / "good.json", valid)
    assert main(["leaderboard", "validate", str(tmp_path / "good.json")]) == 0
    assert "good.json: valid, good (pkg.mod.Agent): 40 runs on 8 tasks" in capsys.readouterr().out


def test_a_missing_task_is_named(valid):
    valid["runs"] = [r for r in valid["runs"] if r["task"] != "FetchSlide"]
    assert _messages(valid) == [
        "runs: no run on task FetchSlide; every suite task needs seeds 111, 222, 333, 444, 555"
    ]


def test_a_missing_seed_is_named(valid):
    del valid["runs"][_index(valid, "HandReach", 555)]
    assert _messages(valid) == [
        "runs: task HandReach lacks study seed(s) 555 (it has 111, 222, 333, 444); every suite "
        "task needs at least 111, 222, 333, 444, 555"
    ]


def test_more_seeds_than_the_study_s_are_fine(valid):
    valid["runs"] += [synthetic_run(task, 666, 0.5) for task in TASKS]
    assert submission.validate(valid) == []


def test_a_wrong_budget_is_reported_per_run(valid):
    valid["runs"][3]["budget"] = dataclasses.asdict(BUDGETS["quick"])
    valid["runs"][4]["budget"]["test_episodes"] = 30  # the paper budget changed with --set
    messages = _messages(valid)
    assert messages[0].startswith(
        "runs[3].budget.name: 'quick', but the leaderboard takes the paper budget only (epochs 50, "
    )
    assert messages[0].endswith("rerun with gcrl-bench run --budget paper")
    quick_epochs = BUDGETS["quick"].epochs
    assert messages[1] == (
        f"runs[3].epochs: 50, but its budget has {quick_epochs} epochs; submit finished runs only"
    )
    assert messages[2] == (
        "runs[4].budget.test_episodes: 30, but the paper budget has 120 (changed with --set?); "
        "rerun at the paper budget unchanged"
    )
    assert len(messages) == 3


def test_bad_types_are_reported_with_their_paths_all_at_once(valid):
    seed_run = _index(valid, "SawyerReachXYZ", 333)
    valid["runs"][seed_run]["seed"] = "333"
    valid["runs"][0]["success_rate"] = 1.5
    valid["runs"][1]["success_curve"][7] = "high"
    valid["runs"][2]["isb"] = "none"
    valid["authors"] = "me"
    del valid["link"]
    assert _messages(valid) == [
        "(top level): 'link' is a required property",
        "authors: 'me' is not of type 'array'",
        "runs: task SawyerReachXYZ lacks study seed(s) 333 (it has 111, 222, 444, 555); every "
        "suite task needs at least 111, 222, 333, 444, 555",
        "runs[0].success_rate: 1.5 is greater than the maximum of 1",
        "runs[0].success_rate: 1.5, but the success curve ends at 0.0; the final success is the "
        "last epoch's",
        "runs[1].success_curve[7]: 'high' is not of type 'number'",
        "runs[2].isb: 'none' is not of type 'number', 'null'",
        "runs[2].isb: 'none', but bias.isb is 1.0; they are the same number",
        f"runs[{seed_run}].seed: '333' is not of type 'integer'",
    ]


def test_a_duplicated_run_is_reported(valid):
    duplicate = _index(valid, "FetchPickAndPlace", 333)
    valid["runs"].append(copy.deepcopy(valid["runs"][duplicate]))
    assert _messages(valid) == [
        f"runs[40]: duplicates runs[{duplicate}] (FetchPickAndPlace, seed 333); keep one run per "
        "task and seed"
    ]


def test_a_task_outside_the_suite_is_refused(valid):
    valid["runs"][5]["task"] = "FetchReach"
    messages = _messages(valid)
    assert messages[1].startswith(
        "runs[5].task: 'FetchReach' is not a task of the suite; the suite is "
    )
    assert messages[0].startswith("runs: task FetchSlide lacks study seed(s) 111 (it has 222, ")


def test_validate_exits_non_zero_and_lists_every_problem_of_every_file(valid, tmp_path, capsys):
    write_json(tmp_path / "good.json", valid)
    broken = copy.deepcopy(valid)
    broken["format"] = 2
    broken["runs"][0]["seed"] = 1.5
    write_json(tmp_path / "broken.json", broken)
    (tmp_path / "nan.json").write_text('{"format": NaN}')
    files = [str(tmp_path / name) for name in ("good.json", "broken.json", "nan.json")]
    assert main(["leaderboard", "validate", *files]) == 1
    out = capsys.readouterr().out
    assert "good.json: valid" in out
    assert "broken.json: 3 problem(s)\n  format: 1 was expected\n" in out
    assert "  runs[0].seed: 1.5 is not of type 'integer'\n" in out
    assert "  runs: task FetchPickAndPlace lacks study seed(s) 111" in out
    assert (
        "nan.json: not a readable JSON file (NaN is not JSON; write null for a missing value)"
        in out
    )


def test_the_name_pattern_is_the_schema_s():
    schema = submission.load_schema()
    assert schema["properties"]["name"]["pattern"] == submission.NAME_PATTERN


# -- submit: bundling a results folder -------------------------------------------------------------
def _write_run(root: Path, task: str, label: str, seed: int, budget: dict, success: float) -> None:
    """The files `gcrl-bench run` leaves for one finished run (numbers made up)."""
    folder = RunFolder(root, task, label, seed)
    epochs = [
        {"epoch": e + 1, "success_rate": success, "env_steps": 10 * (e + 1), "updates": 5 * (e + 1),
         "wall_time": 1.0 + e, "bias": {"isb": 0.5, "tsb": -0.5}, "train": {}}
        for e in range(budget["epochs"])
    ]  # fmt: skip
    config = {"agent": label.split("-n")[0], "label": label, "task": task, "seed": seed,
              "budget": budget, "config": {"n_steps": 3},
              "versions": {"gcrl-bench": "0.1.0"}}  # fmt: skip
    write_json(folder.config, config)
    folder.write_epochs(epochs)
    final = {"success_rate": success, "bias": epochs[-1]["bias"], "epochs": len(epochs),
             "env_steps": epochs[-1]["env_steps"], "updates": epochs[-1]["updates"],
             "wall_time": epochs[-1]["wall_time"],
             "success_curve": [success] * len(epochs)}  # fmt: skip
    write_json(folder.final, final)


def test_submit_bundles_one_agent_of_a_results_folder_into_a_valid_file(tmp_path, capsys):
    root = open_results(tmp_path / "results")
    for task in TASKS:
        for seed in SEEDS:
            _write_run(root, task, "mher-n3", seed, PAPER, 0.25)
    _write_run(root, TASKS[0], "her", 111, PAPER, 0.5)
    out = tmp_path / "mine.json"
    base = ["submit", str(root), "--name", "mine", "--out", str(out)]
    assert main(base) == 2
    assert (
        "holds several agents: her (1 runs), mher-n3 (40 runs); choose one with --agent LABEL"
        in (capsys.readouterr().err)
    )
    meta = [
        "--authors",
        "A. Person, B. Person",
        "--link",
        "https://example.org",
        "--description",
        "x",
    ]
    assert main([*base, "--agent", "mher-n3", *meta]) == 0
    assert f"{out}: valid" in capsys.readouterr().out
    document = json.loads(out.read_text())
    assert document["authors"] == ["A. Person", "B. Person"]
    assert (document["agent"], document["label"], len(document["runs"])) == ("mher", "mher-n3", 40)
    run = document["runs"][0]
    assert (run["task"], run["seed"], run["success_rate"], run["isb"], run["tsb"]) == (
        "FetchPickAndPlace", 111, 0.25, 0.5, -0.5,
    )  # fmt: skip
    assert (
        run["budget"] == PAPER
        and run["n_steps"] == 3
        and run["versions"] == {"gcrl-bench": "0.1.0"}
    )


def test_submit_of_smoke_runs_writes_the_file_and_says_why_it_is_not_valid(tmp_path, capsys):
    root = open_results(tmp_path / "results")
    smoke = dataclasses.asdict(BUDGETS["smoke"])
    _write_run(root, "GridEmpty25", "her", 111, smoke, 0.0)
    out = tmp_path / "smoke.json"
    assert main(["submit", str(root), "--name", "smoke", "--out", str(out)]) == 1
    printed = capsys.readouterr().out
    assert out.exists()
    assert "is not (yet) a valid leaderboard submission" in printed
    assert "(top level): 'authors' is a required property" in printed
    assert (
        "runs[0].budget.name: 'smoke', but the leaderboard takes the paper budget only" in printed
    )
    assert main(["submit", str(root), "--name", "../escape", "--out", str(out)]) == 2


# -- build -----------------------------------------------------------------------------------------
def _mean_heavy(t: int, s: int) -> float:
    """Full success on three tasks, none on five: mean 0.375, but IQM 0.25 (the middle half)."""
    return 1.0 if t < 3 else 0.0


def _steady(t: int, s: int) -> float:
    """About 0.3 everywhere: mean and IQM 0.3."""
    return 0.28 + 0.01 * s


@pytest.fixture
def board_folder(tmp_path):
    folder = tmp_path / "leaderboard"
    steady = synthetic_submission("steady", _steady, isb=None)
    steady["agent"] = "her"  # as if it were the built-in's own submission
    write_json(folder / "submissions" / "steady.json", steady)
    write_json(
        folder / "submissions" / "mean-heavy.json", synthetic_submission("mean-heavy", _mean_heavy)
    )
    return folder


def test_build_ranks_by_iqm_and_writes_the_tables_and_plots(board_folder):
    written = leaderboard.build(board_folder, reps=200)
    assert sorted(p.name for p in written) == [
        "README.md",
        "aggregates.png",
        "index.html",
        "profiles.png",
    ]
    board = leaderboard.compute(
        leaderboard.load_submissions(board_folder / "submissions"), reps=200
    )
    assert [row.name for row in board.rows] == [
        "steady",
        "mean-heavy",
    ]  # the mean alone says otherwise
    steady, heavy = board.rows
    assert steady.aggregates["IQM"].value == pytest.approx(0.30)
    assert (heavy.aggregates["IQM"].value, heavy.aggregates["Mean"].value) == pytest.approx(
        (0.25, 0.375)
    )
    assert heavy.aggregates["Optimality Gap"].value == pytest.approx(0.625)
    low, high = steady.aggregates["IQM"].low, steady.aggregates["IQM"].high
    assert 0.28 <= low < 0.30 < high <= 0.32
    assert heavy.tasks["FetchPickAndPlace"].value == 1.0 and heavy.tasks["GridEmpty50"].value == 0.0
    assert steady.tasks["HandReach"].value == pytest.approx(0.30)
    assert (heavy.isb, heavy.tsb) == (1.0, -1.0) and np.isnan(
        steady.isb
    )  # steady has no Q function
    assert "her" not in board.pending and "br-mher" in board.pending

    readme = (board_folder / "README.md").read_text()
    rows = [
        line for line in readme.splitlines() if line.startswith("| 1 ") or line.startswith("| 2 ")
    ]
    assert rows[0].startswith("| 1 | [steady](https://example.org/paper) | 0.30 [")
    assert rows[1].startswith("| 2 | [mean-heavy](https://example.org/paper) | 0.25 [")
    assert "| 0.38 [" in rows[1] and "| 1.00 | -1.00 |" in rows[1] and "| n/a | n/a |" in rows[0]
    assert "![aggregates](plots/aggregates.png)" in readme
    assert (
        "do not exist yet for: mher, mher-lambda, mmher, is-mher, tmher-lambda, qr-mher, br-mher, "
        "wgcsl." in readme
    )
    page = (board_folder / "index.html").read_text()
    assert page.index('data-name="steady"') < page.index('data-name="mean-heavy"')
    assert "http" not in page.replace("https://example.org/paper", "")  # nothing from the network


def test_build_refuses_invalid_submissions_and_lists_every_problem(board_folder):
    broken = synthetic_submission("broken", _steady)
    broken["runs"][0]["budget"]["epochs"] = 10
    write_json(board_folder / "submissions" / "broken.json", broken)
    write_json(
        board_folder / "submissions" / "renamed.json", synthetic_submission("other", _steady)
    )
    with pytest.raises(leaderboard.LeaderboardError) as error:
        leaderboard.build(board_folder, reps=10)
    message = str(error.value)
    assert "broken.json: runs[0].budget.epochs: 10, but the paper budget has 50" in message
    assert "broken.json: runs[0].epochs: 50, but its budget has 10 epochs" in message
    assert "renamed.json: name: 'other', but the file is renamed.json; name it NAME.json" in message
    assert not (board_folder / "README.md").exists()


def test_an_empty_leaderboard_lists_every_built_in_as_pending(tmp_path):
    from gcrl_bench.agents import builtin_agents

    leaderboard.build(tmp_path)
    readme = (tmp_path / "README.md").read_text()
    assert "No submissions yet." in readme
    assert f"do not exist yet for: {', '.join(builtin_agents())}." in readme
    assert "No submissions yet." in (tmp_path / "index.html").read_text()
    assert not (tmp_path / "plots").exists()


def test_the_committed_leaderboard_is_what_build_makes_of_the_committed_submissions(tmp_path):
    repo = Path(__file__).resolve().parents[1] / "leaderboard"
    shutil.copytree(repo / "submissions", tmp_path / "submissions")
    leaderboard.build(tmp_path, draw=False)
    for name in ("README.md", "index.html"):
        assert (tmp_path / name).read_text() == (repo / name).read_text(), (
            f"leaderboard/{name} is stale: run gcrl-bench leaderboard build and commit it"
        )


# -- the page in a browser -------------------------------------------------------------------------
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SORT_CLICKS = """<script>
(function () {
  var orders = {};
  function names() {
    return Array.prototype.map.call(document.querySelectorAll("#leaderboard tbody tr"),
                                    function (tr) { return tr.getAttribute("data-name"); });
  }
  function click(title) {
    Array.prototype.find.call(document.querySelectorAll("#leaderboard th button"),
                              function (b) { return b.textContent === title; }).click();
    return names();
  }
  orders.initial = names();
  orders.agent = click("agent");
  orders.agentAgain = click("agent");
  orders.iqm = click("IQM");
  orders.iqmAgain = click("IQM");
  orders.mean = click("Mean");
  orders.isb = click("ISB");
  orders.isbAgain = click("ISB");
  var pre = document.createElement("pre");
  pre.id = "orders";
  pre.textContent = JSON.stringify(orders);
  document.body.appendChild(pre);
})();
</script>"""


def _dump_dom(page: Path) -> str:
    """The page's DOM after its scripts ran, from headless Chromium."""
    with tempfile.TemporaryDirectory() as profile:
        flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 f"--user-data-dir={profile}", "--dump-dom"]  # fmt: skip
        done = subprocess.run(
            [CHROMIUM, *flags, page.as_uri()], capture_output=True, text=True, timeout=120,
            env={**os.environ, "HOME": profile},
        )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def _table_rows(dom: str) -> list[list[str]]:
    from html.parser import HTMLParser

    class Rows(HTMLParser):
        def __init__(self):
            super().__init__()
            self.rows, self.cell, self.in_body = [], None, False

        def handle_starttag(self, tag, attrs):
            if tag == "tbody":
                self.in_body = True
            elif tag == "tr" and self.in_body:
                self.rows.append([])
            elif tag == "td" and self.in_body:
                self.cell = ""

        def handle_endtag(self, tag):
            if tag == "td" and self.cell is not None:
                self.rows[-1].append(self.cell)
                self.cell = None
            elif tag == "tbody":
                self.in_body = False

        def handle_data(self, data):
            if self.cell is not None:
                self.cell += data

    parser = Rows()
    parser.feed(dom)
    return parser.rows


@pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium on PATH: apt-get install chromium to run it"
)
def test_the_page_shows_the_table_and_sorts_by_its_headers_in_headless_chromium(board_folder):
    leaderboard.build(board_folder, reps=200, draw=False)
    page = board_folder / "index.html"
    rows = _table_rows(_dump_dom(page))
    assert [row[:2] for row in rows] == [["1", "steady"], ["2", "mean-heavy"]]
    assert rows[0][2].startswith("0.30 [") and rows[1][3].startswith("0.38 [")
    assert rows[1][6:8] == ["1.00", "-1.00"] and rows[0][6:8] == ["n/a", "n/a"]
    assert len(rows[0]) == 2 + 4 + 2 + len(TASKS) + 2

    clicked = board_folder / "clicked.html"
    clicked.write_text(page.read_text().replace("</body>", SORT_CLICKS + "</body>"))
    dom = _dump_dom(clicked)
    orders = json.loads(dom.split('<pre id="orders">')[1].split("</pre>")[0])
    assert orders == {
        "initial": ["steady", "mean-heavy"],
        "agent": ["mean-heavy", "steady"],  # text, A to Z first
        "agentAgain": ["steady", "mean-heavy"],
        "iqm": ["steady", "mean-heavy"],  # higher is better: best first
        "iqmAgain": ["mean-heavy", "steady"],
        "mean": ["mean-heavy", "steady"],
        "isb": ["mean-heavy", "steady"],  # steady has no ISB: n/a goes last
        "isbAgain": ["mean-heavy", "steady"],  # in either direction
    }


@pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium on PATH: apt-get install chromium to run it"
)
def test_the_empty_page_loads_in_headless_chromium(tmp_path):
    leaderboard.build(tmp_path)
    rows = _table_rows(_dump_dom(tmp_path / "index.html"))
    assert rows == [["No submissions yet."]]
