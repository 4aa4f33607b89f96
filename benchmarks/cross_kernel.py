"""How far a replay on other CPU kernels drifts from a submitted run: the measurement behind
`leaderboard verify --check tolerance` (gcrl_bench/board/verify.py).

    python benchmarks/cross_kernel.py leaderboard/submissions/quick/her.json --seeds 111,222
    python benchmarks/cross_kernel.py FILE --ulp-noise   # other kernels, emulated

Replays each chosen run for all its epochs on this machine and prints, per epoch, the submitted
and replayed success rate and mean biases, and the tolerance check's bounds. It says which CPU
and kernels each run recorded and which this machine has. Where this machine computes as the
run's did, the records come back identical; --ulp-noise then emulates kernels that do not: it
moves every network weight by one unit in its last place (up or down, drawn from a generator
seeded 0) before training, the size of the difference between two CPUs' float results.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gcrl_bench.baselines.threads import cpu
from gcrl_bench.board.submission import load_submission
from gcrl_bench.board.verify import (
    bias_tolerance,
    replay,
    select_runs,
    success_shift,
    success_tolerance,
)
from gcrl_bench.envs import task_spec
from gcrl_bench.run.records import describe_cpu


def nudge_by_one_ulp(agent) -> None:
    import numpy as np
    import torch

    rng = np.random.default_rng(0)
    with torch.no_grad():
        for name in sorted(vars(agent)):
            module = getattr(agent, name)
            if not isinstance(module, torch.nn.Module):
                continue
            for p in module.parameters():
                up = torch.as_tensor(rng.random(p.shape) < 0.5)
                toward = torch.where(up, torch.full_like(p, np.inf), torch.full_like(p, -np.inf))
                p.copy_(torch.nextafter(p, toward))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", type=Path)
    parser.add_argument("--seeds", help="comma list (default: all)")
    parser.add_argument("--tasks", help="comma list (default: all)")
    parser.add_argument("--out", type=Path, help="append one JSON line per epoch here")
    parser.add_argument("--ulp-noise", action="store_true", help="emulate other kernels (above)")
    args = parser.parse_args()
    document, _ = load_submission(args.file)
    seeds = [int(s) for s in args.seeds.split(",")] if args.seeds else None
    tasks = args.tasks.split(",") if args.tasks else None
    here = cpu()
    print(
        f"this machine: {describe_cpu(here)}"
        + (", weights moved by one ulp" if args.ulp_noise else "")
    )
    for run in select_runs(document, seeds, tasks):
        made_on = describe_cpu(run["cpu"]) if "cpu" in run else "an unrecorded CPU"
        print(f"{document['name']} {run['task']} seed {run['seed']}, made on {made_on}")
        gamma, episodes = task_spec(run["task"]).gamma, run["budget"]["test_episodes"]
        epochs = len(run["epoch_records"])
        prepare = nudge_by_one_ulp if args.ulp_noise else lambda agent: None
        replayed = replay(document["agent"], run, epochs, mode="tolerance", prepare=prepare).records
        for theirs, ours in zip(run["epoch_records"], replayed, strict=True):
            row = {
                "agent": document["name"],
                "task": run["task"],
                "seed": run["seed"],
                "epoch": theirs["epoch"],
                "made_on": run.get("cpu"),
                "replayed_on": here,
                "ulp_noise": args.ulp_noise,
                "success": [theirs["success_rate"], ours["success_rate"]],
                "success_bound": success_tolerance(
                    theirs["success_rate"], ours["success_rate"], episodes, epochs
                ),
            }
            text = (
                f"  epoch {theirs['epoch']}: success {theirs['success_rate']:.3f} -> "
                f"{ours['success_rate']:.3f} (bound {row['success_bound']:.3f})"
            )
            for key in ("isb", "tsb"):
                a, b = (theirs.get("bias") or {}).get(key), (ours.get("bias") or {}).get(key)
                if a is not None and b is not None:
                    row[key] = [a, b]
                    shift = success_shift(key, theirs, ours)
                    row[f"{key}_bound"] = bias_tolerance(a, gamma, shift)
                    text += f", {key} {a:.3f} -> {b:.3f} (bound {row[f'{key}_bound']:.3g})"
            print(text, flush=True)
            if args.out:
                with args.out.open("a") as f:
                    f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
