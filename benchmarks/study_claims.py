"""The study's results claims as data: each claim's section, its words, and the comparisons of
the suite's runs that test it. benchmarks/claims.py measures them against the records and writes
docs/claims.md.

A comparison is a weighted sum of agents' mean scores over seeds (a contrast): `better` makes
A - B (A is better than B), `lead_grows` an agent's lead over others at a larger n minus the same
at a smaller one, `near` and `tie` a value or a difference the claim says is about v or 0.
Labels are the suite's run labels (`br-mher-n3`, `her`); tasks the suite's names.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

STUDY_SEEDS = (111, 222, 333, 444, 555)
STUDY_EPOCHS = 50  # the study's protocol (the paper budget)
MARGIN = 0.10  # of a success rate: "around v" and "the same as" mean within this of v

FETCH = ("FetchPickAndPlace", "FetchSlide")
HAND = ("HandReach", "HandManipulateBlockRotateXYZ")
SAWYER = ("SawyerReachXYZ", "SawyerPushAndReachEasy")
GRID = ("GridEmpty25", "GridEmpty50")
SUITE = FETCH + HAND + SAWYER + GRID
ROTATE = "HandManipulateBlockRotateXYZ"

# the suite's agents in the study's order; HER and WGCSL have no window n
AGENTS = (
    "her", "mher", "mher-lambda", "mmher", "is-mher", "tmher-lambda", "qr-mher", "br-mher", "wgcsl"
)  # fmt: skip
ONE_STEP = ("her", "wgcsl")
OTHER_MULTI = ("mher", "mher-lambda", "mmher", "is-mher")  # Figs. I-II's other n-step agents


def steps(task: str) -> tuple[int, ...]:
    """The windows n the study ran on a task: 3, 5, 7 on robotics, 3, 5, 10 on the grid."""
    return (3, 5, 10) if task in GRID else (3, 5, 7)


def lab(agent: str, n: int) -> str:
    """The suite's run label of the study's agent at window n: `br-mher-n3`, `her`."""
    return agent if agent in ONE_STEP else f"{agent}-n{n}"


def agent_and_steps(label: str) -> tuple[str, int | None]:
    """`br-mher-n3` -> ("br-mher", 3); `her` -> ("her", None)."""
    match = re.fullmatch(r"(.+)-n(\d+)", label)
    return (match.group(1), int(match.group(2))) if match else (label, None)


# -- scores (what each is: benchmarks/claims.py) ---------------------------------------------------
Score = Literal["final", "auc", "isb_abs", "tsb_abs", "fall"]
LOWER_IS_BETTER = ("isb_abs", "tsb_abs", "fall")


# -- claims as data --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Term:
    """weight x the mean score over seeds of one agent label on one task."""

    weight: float
    task: str
    label: str


@dataclass(frozen=True)
class Comparison:
    """One test of a claim: a weighted sum of mean scores (a contrast) that the claim says is
    above 0 (`greater`) or within MARGIN of `target` (`near`)."""

    text: str
    score: Score
    terms: tuple[Term, ...]
    kind: Literal["greater", "near"] = "greater"
    target: float = 0.0


@dataclass(frozen=True)
class Claim:
    """One results claim of the study's text and the comparisons that test it: all of them hold
    where the claim holds."""

    id: str
    section: str
    quote: str  # the study's words, verbatim
    kind: str  # ordering, value, tie, gap, bias, stability
    tested_as: str  # how the words become comparisons
    comparisons: tuple[Comparison, ...]
    epochs: int = STUDY_EPOCHS  # the study's protocol: 50 epochs, its five seeds
    seeds: tuple[int, ...] = STUDY_SEEDS

    @property
    def groups(self) -> list[tuple[str, str]]:
        """(task, label) of every agent the claim needs, in suite and study order."""
        found = {(t.task, t.label) for c in self.comparisons for t in c.terms}
        return sorted(found, key=group_order)


def group_order(group: tuple[str, str]) -> tuple[int, int, int]:
    agent, n = agent_and_steps(group[1])
    return SUITE.index(group[0]) if group[0] in SUITE else len(SUITE), AGENTS.index(agent), n or 0


def better(score: Score, task: str, first: str, second: str) -> Comparison:
    """`first` scores better than `second` on `task` (higher, or lower for a bias or a fall)."""
    sign = -1.0 if score in LOWER_IS_BETTER else 1.0
    op = "<" if score in LOWER_IS_BETTER else ">"
    terms = (Term(sign, task, first), Term(-sign, task, second))
    return Comparison(f"{first} {op} {second}, {task}", score, terms)


def near(score: Score, task: str, label: str, value: float) -> Comparison:
    """`label`'s mean score on `task` is within MARGIN of `value`."""
    return Comparison(
        f"{label} = {value:.2f}, {task}", score, (Term(1.0, task, label),), "near", value
    )


def tie(score: Score, task: str, first: str, second: str) -> Comparison:
    """`first` and `second` score within MARGIN of each other on `task`."""
    terms = (Term(1.0, task, first), Term(-1.0, task, second))
    return Comparison(f"{first} = {second}, {task}", score, terms, "near", 0.0)


def lead(task: str, agent: str, others: Sequence[str], n: int, weight: float) -> tuple[Term, ...]:
    """weight x (agent's mean score - the mean of the others' mean scores), all at window n."""
    mine = (Term(weight, task, lab(agent, n)),)
    return mine + tuple(Term(-weight / len(others), task, lab(o, n)) for o in others)


def lead_grows(
    score: Score, task: str, agent: str, others: Sequence[str], small: int, big: int
) -> Comparison:
    """`agent`'s lead over the mean of `others` is larger at window `big` than at `small`."""
    terms = lead(task, agent, others, big, 1.0) + lead(task, agent, others, small, -1.0)
    text = f"{agent} lead over {', '.join(others)}: n{big} > n{small}, {task}"
    return Comparison(text, score, terms)


def both_biases(task: str, first: str, second: str) -> tuple[Comparison, ...]:
    return better("isb_abs", task, first, second), better("tsb_abs", task, first, second)


Windows = Callable[[str], Sequence[int]]  # task -> the n to test on it


def every(
    tasks: Iterable[str],
    make: Callable[[str, int], Comparison | tuple[Comparison, ...]],
    windows: Windows = steps,
) -> tuple[Comparison, ...]:
    """make(task, n) for each task and each n of windows(task) (the study's, by default),
    flattened: `make` gives one comparison or a tuple of them."""
    out: list[Comparison] = []
    for task in tasks:
        for n in windows(task):
            made = make(task, n)
            out.extend(made if isinstance(made, tuple) else (made,))
    return tuple(out)


def only(*ns: int) -> Windows:
    """windows for `every`: these n on every task."""
    return lambda task: ns


def beyond_three(task: str) -> tuple[int, ...]:
    """windows for `every`: the study's n above 3 (5 and 7, or 5 and 10 on the grid)."""
    return steps(task)[1:]


def largest(task: str) -> int:
    return steps(task)[-1]


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "D.1-1",
        "D.1",
        "The robust advantages delineated in the main text persist for smaller step sizes such "
        "as 3 or 5.",
        "ordering",
        "BR-MHER's final success above that of each other agent of Figs. I-II (HER, MHER, "
        "MHER(λ), MMHER, IS-MHER, WGCSL) on every task at n = 3 and 5; the main text's "
        "advantages are not in this text, so this is their plain reading",
        every(
            SUITE,
            lambda t, n: tuple(
                better("final", t, lab("br-mher", n), lab(o, n))
                for o in ("her", *OTHER_MULTI, "wgcsl")
            ),
            only(3, 5),
        ),
    ),
    Claim(
        "D.1-2",
        "D.1",
        "It is observed that BR-MHER consistently mitigates off-policy bias, as evidenced by the "
        "ISB and TSB levels in Figs. I(b, c) and II(b,c).",
        "bias",
        "BR-MHER's |ISB| and |TSB| below those of MHER, MHER(λ), MMHER and IS-MHER on every task "
        "at n = 3 and 5",
        every(
            SUITE,
            lambda t, n: tuple(
                c for o in OTHER_MULTI for c in both_biases(t, lab("br-mher", n), lab(o, n))
            ),
            only(3, 5),
        ),
    ),
    Claim(
        "D.1-3",
        "D.1",
        "As depicted in Figs. I(a) and II(a), BR-MHER overtakes the learning efficiency of HER in "
        "`HandManipulateBlockRotateXYZ-v0`",
        "ordering",
        "BR-MHER's mean success above HER's on HandManipulateBlockRotateXYZ at n = 3 and 5",
        every((ROTATE,), lambda t, n: better("auc", t, lab("br-mher", n), "her"), only(3, 5)),
    ),
    Claim(
        "D.1-4",
        "D.1",
        "although it aligns with HER’s efficiency in a seven-step learning context.",
        "tie",
        "BR-MHER's mean success within 0.10 of HER's on HandManipulateBlockRotateXYZ at n = 7",
        (tie("auc", ROTATE, "br-mher-n7", "her"),),
    ),
    Claim(
        "D.1-5",
        "D.1",
        "This trend highlights that BR-MHER is similarly impacted by the detrimental effects of "
        "off-policy biases with increasing step-size.",
        "ordering",
        "BR-MHER's mean success on HandManipulateBlockRotateXYZ higher at n = 3 than at n = 7 "
        "(HER has no n, so a lead over HER that shrinks with n is BR-MHER's own fall)",
        (better("auc", ROTATE, "br-mher-n3", "br-mher-n7"),),
    ),
    Claim(
        "D.1-6",
        "D.1",
        "Concurrently, BR-MHER reaps greater advantages than other GCRL methods in grid-world "
        "tasks with step-size augmentation.",
        "gap",
        "on both grid tasks, BR-MHER's lead in final success over the mean of MHER, MHER(λ), "
        "MMHER and IS-MHER larger at n = 5 than at n = 3, and at n = 10 than at n = 5",
        tuple(
            lead_grows("final", t, "br-mher", OTHER_MULTI, small, big)
            for t in GRID
            for small, big in ((3, 5), (5, 10))
        ),
    ),
    Claim(
        "D.1-7",
        "D.1",
        "No significant performance shifts are noted for other tasks.",
        "tie",
        "BR-MHER's final success at n = 5 and at n = 7 within 0.10 of its success at n = 3 on "
        "the tasks other than HandManipulateBlockRotateXYZ and the grid",
        every(
            ("FetchPickAndPlace", "FetchSlide", "HandReach", *SAWYER),
            lambda t, n: tie("final", t, lab("br-mher", n), "br-mher-n3"),
            only(5, 7),
        ),
    ),
    Claim(
        "D.1-8",
        "D.1",
        "An analysis of the performance differential among various multi-step GCRL methods "
        "reveals expanding gaps in `FetchPickAndPlace-v1`, `Hand` tasks, and grid-world tasks.",
        "gap",
        "BR-MHER's lead in final success over the mean of MHER, MHER(λ), MMHER and IS-MHER larger "
        "at the largest n (7; 10 on the grid) than at n = 3 on FetchPickAndPlace, both Hand tasks "
        "and both grid tasks (the text's next sentence reads the gaps as BR-MHER's robustness)",
        tuple(
            lead_grows("final", t, "br-mher", OTHER_MULTI, 3, largest(t))
            for t in ("FetchPickAndPlace", *HAND, *GRID)
        ),
    ),
    Claim(
        "D.1-9",
        "D.1",
        "Moreover, we find the performance does not decrease monotonically as the step-size "
        "increases. Each multi-step GCRL method seems to have the best step-size for learning.",
        "ordering",
        "the text's example: MHER(λ)'s final success on GridEmpty25 higher at n = 5 than at n = 3 "
        "and than at n = 10",
        (
            better("final", "GridEmpty25", "mher-lambda-n5", "mher-lambda-n3"),
            better("final", "GridEmpty25", "mher-lambda-n5", "mher-lambda-n10"),
        ),
    ),
    Claim(
        "D.1-10",
        "D.1",
        "Take the `Simple-MiniGrid-Empty-25x25-v0` for example, $MHER(\\lambda)$ reaches around "
        "75% success rates with three-step learning",
        "value",
        "MHER(λ)'s final success on GridEmpty25 at n = 3 within 0.10 of 0.75",
        (near("final", "GridEmpty25", "mher-lambda-n3", 0.75),),
    ),
    Claim(
        "D.1-11",
        "D.1",
        "arising to 85% with five-step",
        "value",
        "MHER(λ)'s final success on GridEmpty25 at n = 5 within 0.10 of 0.85",
        (near("final", "GridEmpty25", "mher-lambda-n5", 0.85),),
    ),
    Claim(
        "D.1-12",
        "D.1",
        "while dropping to 40% with ten-step learning.",
        "value",
        "MHER(λ)'s final success on GridEmpty25 at n = 10 within 0.10 of 0.40",
        (near("final", "GridEmpty25", "mher-lambda-n10", 0.40),),
    ),
    Claim(
        "D.1-13",
        "D.1",
        "In contrast, BR-MHER can stably reach 100%.",
        "value",
        "BR-MHER's final success on GridEmpty25 within 0.10 of 1.00 at n = 3, 5 and 10",
        every(("GridEmpty25",), lambda t, n: near("final", t, lab("br-mher", n), 1.0)),
    ),
    Claim(
        "D.1-14",
        "D.1",
        "We also notice that there is a special case in `HandManipulateBlockRotateXYZ-v0` that "
        "IS-MHER keeps the same performance as HER when $n = 3, 5$ and 7 .",
        "tie",
        "IS-MHER's final success within 0.10 of HER's on HandManipulateBlockRotateXYZ at n = 3, "
        "5 and 7",
        every((ROTATE,), lambda t, n: tie("final", t, lab("is-mher", n), "her")),
    ),
    Claim(
        "D.2-1",
        "D.2",
        "From Figs. III-V(a), it is evident that MHER(λ) consistently enhances the stability of "
        "MHER across diverse tasks and step sizes, thereby providing a more stable performance "
        "trajectory.",
        "stability",
        "MHER(λ)'s mean fall smaller than MHER's on every task at every n",
        every(SUITE, lambda t, n: better("fall", t, lab("mher-lambda", n), lab("mher", n))),
    ),
    Claim(
        "D.2-2",
        "D.2",
        "Our variant, TMHER(λ), stands as a further consistent enhancement of MHER(λ), "
        "universally exhibiting positive advancements in success performance, learning "
        "efficiency, and off-policy bias mitigation over MHER(λ) across all cases.",
        "ordering, bias",
        "TMHER(λ) above MHER(λ) in final and in mean success, and below it in |ISB| and |TSB|, on "
        "every task at every n",
        every(
            SUITE,
            lambda t, n: tuple(
                better(s, t, lab("tmher-lambda", n), lab("mher-lambda", n))
                for s in ("final", "auc", "isb_abs", "tsb_abs")
            ),
        ),
    ),
    Claim(
        "D.2-3",
        "D.2",
        "As delineated in Figs. III-V(a), significant improvements with TMHER(λ) are notably "
        "observed in three tasks: `HandReach-v0` and two grid-world tasks.",
        "ordering",
        "TMHER(λ)'s final success above MHER(λ)'s on HandReach and both grid tasks at every n",
        every(
            ("HandReach", *GRID),
            lambda t, n: better("final", t, lab("tmher-lambda", n), lab("mher-lambda", n)),
        ),
    ),
    Claim(
        "D.2-4",
        "D.2",
        "It is imperative to note that TMHER(λ) outperforms MHER(λ) in `FetchSlide-v1`, a task "
        "where the comprehensive integration of BR-MHER falls short.",
        "ordering",
        "on FetchSlide at every n, TMHER(λ)'s final success above MHER(λ)'s and above BR-MHER's",
        every(
            ("FetchSlide",),
            lambda t, n: (
                better("final", t, lab("tmher-lambda", n), lab("mher-lambda", n)),
                better("final", t, lab("tmher-lambda", n), lab("br-mher", n)),
            ),
        ),
    ),
    Claim(
        "D.2-5",
        "D.2",
        "This observation highlights the potential detrimental impact of quantile regression on "
        "the performance within the `FetchSlide-v1` context.",
        "ordering",
        "on FetchSlide at every n, the quantile loss lowers final success: MHER(λ) above "
        "QR-MHER, TMHER(λ) above BR-MHER",
        every(
            ("FetchSlide",),
            lambda t, n: (
                better("final", t, lab("mher-lambda", n), lab("qr-mher", n)),
                better("final", t, lab("tmher-lambda", n), lab("br-mher", n)),
            ),
        ),
    ),
    Claim(
        "D.2-6",
        "D.2",
        "Concurrently, despite the improvements in off-policy biases with TMHER(λ) over MHER(λ), "
        "Figs. III-V(b,c) reveal that off-policy biases, as indicated by ISB and TSB, maintain "
        "high levels in tasks such as `FetchSlide-v1` and `HandManipulateBlockRotateXYZ-v0`.",
        "bias",
        "TMHER(λ)'s |ISB| and |TSB| above BR-MHER's on FetchSlide and HandManipulateBlockRotateXYZ "
        "at every n (high against the full method; the text names no reference level)",
        every(
            ("FetchSlide", ROTATE),
            lambda t, n: both_biases(t, lab("br-mher", n), lab("tmher-lambda", n)),
        ),
    ),
    Claim(
        "D.2-7",
        "D.2",
        "In the examination of QR-MHER’s performance as depicted in Figs. III-V(a), QR-MHER is "
        "observed to markedly excel over TMHER(λ) within the contexts of `FetchPickAndPlace-v1` "
        "and `HandManipulateBlockRotateXYZ-v0`.",
        "ordering",
        "QR-MHER's final success above TMHER(λ)'s on FetchPickAndPlace and "
        "HandManipulateBlockRotateXYZ at every n",
        every(
            ("FetchPickAndPlace", ROTATE),
            lambda t, n: better("final", t, lab("qr-mher", n), lab("tmher-lambda", n)),
        ),
    ),
    Claim(
        "D.2-8",
        "D.2",
        "Observations from Figs. III-V(b,c) denote that QR-MHER markedly diminishes the "
        "off-policy biases of MHER(λ) across all tasks, with the exception of `HandReach-v0` and "
        "grid-world tasks.",
        "bias",
        "QR-MHER's |ISB| and |TSB| below MHER(λ)'s on every task but HandReach and the grid, at "
        "every n",
        every(
            ("FetchPickAndPlace", "FetchSlide", ROTATE, *SAWYER),
            lambda t, n: both_biases(t, lab("qr-mher", n), lab("mher-lambda", n)),
        ),
    ),
    Claim(
        "D.2-9",
        "D.2",
        "In these exceptional tasks, TMHER(λ) demonstrates superior bias mitigation capabilities.",
        "bias",
        "TMHER(λ)'s |ISB| and |TSB| below QR-MHER's on HandReach and both grid tasks at every n",
        every(
            ("HandReach", *GRID),
            lambda t, n: both_biases(t, lab("tmher-lambda", n), lab("qr-mher", n)),
        ),
    ),
    Claim(
        "D.2-10",
        "D.2",
        "Despite the evidence in Fig. III(a) demonstrating QR-MHER’s augmented learning "
        "efficiency relative to TMHER(λ) in grid-world tasks when n is 3",
        "ordering",
        "QR-MHER's mean success above TMHER(λ)'s on both grid tasks at n = 3",
        every(
            GRID, lambda t, n: better("auc", t, lab("qr-mher", n), lab("tmher-lambda", n)), only(3)
        ),
    ),
    Claim(
        "D.2-11",
        "D.2",
        "this efficiency superiority is overshadowed by TMHER(λ) as n augments.",
        "ordering",
        "TMHER(λ)'s mean success above QR-MHER's on both grid tasks at n = 5 and 10",
        every(
            GRID,
            lambda t, n: better("auc", t, lab("tmher-lambda", n), lab("qr-mher", n)),
            only(5, 10),
        ),
    ),
    Claim(
        "D.2-12",
        "D.2",
        "This integration leads to a superior performance that transcends the peak efficiencies "
        "of both QR-MHER and TMHER(λ).",
        "ordering",
        "BR-MHER's mean success above QR-MHER's and TMHER(λ)'s on every task but FetchSlide "
        "(where the text notes a decline, D.2-16) at every n",
        every(
            tuple(t for t in SUITE if t != "FetchSlide"),
            lambda t, n: tuple(
                better("auc", t, lab("br-mher", n), lab(o, n)) for o in ("qr-mher", "tmher-lambda")
            ),
        ),
    ),
    Claim(
        "D.2-13",
        "D.2",
        "In `HandReach-v0` and grid-world tasks, as depicted in Figs. III-V(a), BR-MHER "
        "demonstrates an augmented performance compared to the two aforementioned variants.",
        "ordering",
        "BR-MHER's final success above QR-MHER's and TMHER(λ)'s on HandReach and both grid tasks "
        "at every n",
        every(
            ("HandReach", *GRID),
            lambda t, n: tuple(
                better("final", t, lab("br-mher", n), lab(o, n))
                for o in ("qr-mher", "tmher-lambda")
            ),
        ),
    ),
    Claim(
        "D.2-14",
        "D.2",
        "Additionally, the magnitudes of both ISB and TSB are notably reduced, indicative of "
        "enhanced off-policy bias mitigation, as evident in Figs. III-V(b,c).",
        "bias",
        "on the same tasks (HandReach, both grid tasks), BR-MHER's |ISB| and |TSB| below "
        "QR-MHER's and TMHER(λ)'s at every n",
        every(
            ("HandReach", *GRID),
            lambda t, n: tuple(
                c
                for o in ("qr-mher", "tmher-lambda")
                for c in both_biases(t, lab("br-mher", n), lab(o, n))
            ),
        ),
    ),
    Claim(
        "D.2-15",
        "D.2",
        "Notably, in these tasks where TMHER(λ) surpasses QR-MHER, BR-MHER further diminishes "
        "both off-policy biases.",
        "bias",
        "BR-MHER's |ISB| and |TSB| below TMHER(λ)'s on HandReach and both grid tasks (the tasks "
        "D.2-9 names) at every n",
        every(
            ("HandReach", *GRID),
            lambda t, n: both_biases(t, lab("br-mher", n), lab("tmher-lambda", n)),
        ),
    ),
    Claim(
        "D.2-16",
        "D.2",
        "Despite a noted performance decline in `FetchSlide-v1` due to quantile regression, "
        "BR-MHER maintains robust performance across a variety of tasks and multi-step learning "
        "step sizes.",
        "ordering, tie",
        "on FetchSlide at every n, BR-MHER's final success below TMHER(λ)'s (the decline); on "
        "every other task, BR-MHER's final success at n = 5 and at the largest n within 0.10 of "
        "its success at n = 3",
        every(
            ("FetchSlide",),
            lambda t, n: better("final", t, lab("tmher-lambda", n), lab("br-mher", n)),
        )
        + every(
            tuple(t for t in SUITE if t != "FetchSlide"),
            lambda t, n: tie("final", t, lab("br-mher", n), "br-mher-n3"),
            beyond_three,
        ),
    ),
    Claim(
        "A.3-1",
        "A.3 (background: MHER, Yang et al., 2021)",
        "MHER enables the agent to learn faster from n -step targets.",
        "ordering",
        "MHER's mean success above HER's on every task at every n",
        every(SUITE, lambda t, n: better("auc", t, lab("mher", n), "her")),
    ),
    Claim(
        "B-1",
        "B",
        "This innovation stands as a systematic approach to significantly mitigate the "
        "challenges posed by both shooting bias and shifting bias.",
        "bias",
        "BR-MHER's |ISB| and |TSB| below MHER's (the uncorrected n-step target) on every task at "
        "every n",
        every(SUITE, lambda t, n: both_biases(t, lab("br-mher", n), lab("mher", n))),
    ),
)
