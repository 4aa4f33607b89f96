"""benchmarks/claims.py: the committed docs/claims.md is current against the records, and the
verdict maths on small hand-made numbers. No training: records are written by hand."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import pytest
from scipy import stats

from gcrl_bench.run.records import RunFolder, write_json

ROOT = Path(__file__).resolve().parent.parent


def load_claims():
    """benchmarks/claims.py as a module; it imports benchmarks/study_claims.py beside it, as
    running it as a script does."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    spec = importlib.util.spec_from_file_location("claims", ROOT / "benchmarks" / "claims.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["claims"] = module  # dataclasses look their module up while it loads
    spec.loader.exec_module(module)
    return module


claims = load_claims()
study_claims = sys.modules["study_claims"]  # imported by claims.py
PAPER = {
    "name": "paper",
    "epochs": 50,
    "cycles_per_epoch": None,
    "episodes_per_cycle": 12,
    "batches_per_cycle": 40,
    "test_episodes": 120,
    "max_random_episodes": None,
}
HEAD = subprocess.run(
    ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True
).stdout.strip()
BEFORE = subprocess.run(  # the commit before the boundary: its records are stale
    ["git", "-C", str(ROOT), "rev-parse", f"{claims.BOUNDARY}~1"], capture_output=True, text=True
).stdout.strip()


def run(label: str, seed: int, curve, budget: str = "paper", task: str = "GridEmpty25"):
    epochs = tuple(claims.Epoch(s, None, None) for s in curve)
    return claims.Run("made here", task, label, seed, budget, HEAD, epochs)


# -- the committed page --------------------------------------------------------------------------
def test_committed_page_is_current():
    evidence = claims.load_evidence(claims.SUBMISSIONS, claims.RESULTS, claims.STALE)
    fresh = claims.render(evidence)
    written = claims.PAGE.read_text()
    assert written == fresh, (
        f"docs/claims.md is stale in: {claims.stale_parts(written, fresh)}; "
        "run python benchmarks/claims.py"
    )


def test_check_names_the_stale_part(tmp_path, capsys):
    page = tmp_path / "claims.md"
    page.write_text(
        claims.PAGE.read_text().replace("**Verdict: not measured.**", "**Verdict: x**", 1)
    )
    assert claims.main(["--check", "--out", str(page)]) == 1
    said = capsys.readouterr().err
    assert "stale" in said and "D.1-3" in said and "Summary" not in said
    assert claims.main(["--check", "--out", str(tmp_path / "missing.md")]) == 1
    assert "missing" in capsys.readouterr().err


# -- intervals ---------------------------------------------------------------------------------
def test_welch_contrast_of_two_groups_is_welchs_interval():
    a, b = [1.0, 2.0, 3.0], [0.0, 0.0, 1.0]
    got = claims.welch_contrast([(1.0, a), (-1.0, b)])
    want = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert got.value == pytest.approx(5 / 3)
    assert (got.low, got.high) == (pytest.approx(want.low), pytest.approx(want.high))


def test_welch_contrast_of_one_group_is_students_interval():
    x = [0.2, 0.4, 0.9]
    got = claims.welch_contrast([(1.0, x)])
    half = stats.t.ppf(0.975, 2) * stats.tstd(x) / math.sqrt(3)
    assert (got.low, got.high) == (pytest.approx(0.5 - half), pytest.approx(0.5 + half))


def test_welch_contrast_edge_cases():
    one_seed = claims.welch_contrast([(1.0, [0.5]), (-1.0, [0.1, 0.2])])
    assert one_seed.value == pytest.approx(0.35) and math.isnan(one_seed.low)
    alike = claims.welch_contrast([(1.0, [1.0, 1.0]), (-1.0, [0.5, 0.5])])
    assert (alike.value, alike.low, alike.high) == (0.5, 0.5, 0.5)


# -- verdicts ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "low, high, found, verdict",
    [
        (0.05, 0.30, "above 0", "reproduced"),
        (-0.05, 0.30, "across 0", "inconclusive"),
        (-0.30, -0.05, "below 0", "contradicted"),
        (math.nan, math.nan, "no interval", "inconclusive"),
    ],
)
def test_ordering_verdicts(low, high, found, verdict):
    estimate = claims.Estimate(0.1, low, high)
    assert claims.outcome("greater", estimate) == found
    assert claims.verdict_of(found) == verdict


@pytest.mark.parametrize(
    "low, high, verdict",
    [(0.70, 0.80, "reproduced"), (0.60, 0.70, "inconclusive"), (0.30, 0.60, "contradicted")],
)
def test_value_verdicts_use_the_margin(low, high, verdict):
    found = claims.outcome("near", claims.Estimate((low + high) / 2, low, high), 0.75)
    assert claims.verdict_of(found) == verdict


def test_a_claims_verdict_from_its_comparisons():
    verdict = claims.claim_verdict
    assert verdict(["reproduced", "reproduced"]) == "reproduced"
    assert verdict(["reproduced", "contradicted", "not measured"]) == "contradicted"
    assert verdict(["reproduced", "not measured"]) == "inconclusive"
    assert verdict(["inconclusive", "reproduced"]) == "inconclusive"
    assert verdict(["not measured", "not measured"]) == "not measured"


# -- comparisons against runs ------------------------------------------------------------------
def test_full_protocol_gives_a_verdict_and_a_shorter_one_stays_inconclusive():
    comparison = study_claims.better("final", "GridEmpty25", "br-mher-n3", "her")
    high, low = [0.1] * 49, [0.0] * 49
    full = [run("br-mher-n3", s, high + [0.9 + s / 1e4]) for s in (111, 222, 333)]
    full += [run("her", s, low + [0.1 + s / 1e4]) for s in (111, 222, 333)]
    result = claims.evaluate(comparison, claims.index_runs(full))
    assert (result.level, result.epochs, result.found, result.verdict) == (
        "protocol",
        50,
        "above 0",
        "reproduced",
    )
    assert result.estimate.value == pytest.approx(0.8)
    partial = [r.cut(10) for r in full]
    result = claims.evaluate(comparison, claims.index_runs(partial))
    assert (result.level, result.epochs, result.verdict) == ("partial", 10, "inconclusive")
    assert result.reason == "partial: 10 of 50 epochs"
    mixed = full[:3] + partial[3:]  # HER at 10 epochs: BR-MHER's runs are cut to 10
    result = claims.evaluate(comparison, claims.index_runs(mixed))
    assert (result.level, result.epochs) == ("partial", 10)
    assert result.estimate.value == pytest.approx(0.1)


def test_other_budget_missing_agents_and_single_seeds():
    comparison = study_claims.better("auc", "GridEmpty25", "br-mher-n3", "her")
    quick = [run(lbl, s, [0.5] * 5, "quick") for lbl in ("br-mher-n3", "her") for s in (111, 222)]
    result = claims.evaluate(comparison, claims.index_runs(quick))
    assert (result.level, result.verdict, result.reason) == (
        "other budget",
        "inconclusive",
        "other budget: quick",
    )
    alone = claims.evaluate(comparison, claims.index_runs(quick[:2]))
    assert (alone.level, alone.verdict) == ("none", "not measured")
    one_seed = [run("br-mher-n3", 111, [1.0] * 50), run("her", 111, [0.0] * 50)]
    result = claims.evaluate(comparison, claims.index_runs(one_seed))
    assert (result.found, result.verdict, result.reason) == (
        "no interval",
        "inconclusive",
        "fewer than 2 seeds",
    )
    other_seed = [run("br-mher-n3", 7, [1.0] * 50), run("her", 7, [0.0] * 50)]
    assert claims.evaluate(comparison, claims.index_runs(other_seed)).verdict == "not measured"


def test_scores_of_a_run():
    r = run("her", 111, [0.2, 0.6, 0.4, 0.8])
    assert claims.run_score(r, "final") == pytest.approx(0.8)
    assert claims.run_score(r, "auc") == pytest.approx(0.5)
    assert claims.run_score(r, "fall") == pytest.approx(0.05)  # falls 0.2 at one of 4 epochs
    assert claims.run_score(r, "isb_abs") is None


# -- reading records ---------------------------------------------------------------------------
def write_run(root: Path, label: str, seed: int, commit: str, finished=True, **extra) -> None:
    agent = claims.agent_and_steps(label)[0]
    folder = RunFolder(root, "FetchPickAndPlace", label, seed)
    budget = {**PAPER, "epochs": 2}
    config = {
        "agent": agent,
        "label": label,
        "task": "FetchPickAndPlace",
        "seed": seed,
        "budget": budget,
        "config": {},
        "code": {"commit": commit, "modified": False},
        **extra,
    }
    write_json(folder.config, config)
    records = [
        {
            "epoch": e,
            "success_rate": 0.1 * e,
            "env_steps": 600 * e,
            "updates": 2000 * e,
            "wall_time": 60.0 * e,
            "bias": {"isb_abs": 1.0, "tsb_abs": 2.0},
            "train": {},
        }
        for e in (1, 2)
    ]
    folder.write_epochs(records)
    if finished:
        last = records[-1]
        write_json(
            folder.final,
            {
                "success_rate": last["success_rate"],
                "epochs": 2,
                "env_steps": last["env_steps"],
                "updates": last["updates"],
                "success_curve": [0.1, 0.2],
                "bias": last["bias"],
                "wall_time": last["wall_time"],
            },
        )


def test_which_records_count(tmp_path):
    results = tmp_path / "lite"
    write_run(results, "her", 111, HEAD)
    write_run(results, "her", 222, HEAD, finished=False)
    write_run(results, "her", 333, BEFORE)
    write_run(results, "br-mher-n3", 111, HEAD, overlap=True)
    evidence = claims.load_evidence(tmp_path / "no-submissions", [results], tmp_path / "no")
    assert [(r.label, r.seed, r.budget, len(r.epochs)) for r in evidence.runs] == [
        ("her", 111, "paper", 2)
    ]
    why = " ".join(evidence.excluded)
    assert "seed222 (unfinished)" in why
    assert f"before {claims.BOUNDARY}" in why and "seed333" in why
    assert "overlap" in why and "br-mher-n3/seed111" in why


def test_commands_make_exactly_the_runs_needed():
    groups = [
        ("GridEmpty25", "her"),
        ("GridEmpty25", "br-mher-n3"),
        ("GridEmpty50", "br-mher-n3"),
        ("GridEmpty25", "br-mher-n10"),
    ]
    assert claims.commands(groups) == [
        "gcrl-bench run --agent her --task GridEmpty25 --budget paper --seeds 5 --jobs 2",
        "gcrl-bench run --agent br-mher --task GridEmpty25,GridEmpty50 --budget paper --steps 3 "
        "--seeds 5 --jobs 2",
        "gcrl-bench run --agent br-mher --task GridEmpty25 --budget paper --steps 10 --seeds 5 "
        "--jobs 2",
    ]


def test_claims_name_agents_tasks_and_windows_the_study_ran():
    ids = [c.id for c in claims.CLAIMS]
    assert len(ids) == len(set(ids))
    for claim in claims.CLAIMS:
        assert claim.comparisons, claim.id
        for task, label in claim.groups:
            agent, n = claims.agent_and_steps(label)
            assert task in claims.SUITE and agent in claims.AGENTS, (claim.id, task, label)
            assert (n is None) == (agent in claims.ONE_STEP), (claim.id, label)
            assert n is None or n in study_claims.steps(task), (claim.id, task, label)
