#!/usr/bin/env bash
# Submits the built-in agents' runs of one results folder to one track, each under its label:
#   gcrl-bench run --agent all --task quick --budget quick --seeds 5 --jobs 2 --out RESULTS
#   bash leaderboard/submit_builtins.sh RESULTS quick
# then `gcrl-bench leaderboard build`. The links are the papers that define each agent.
set -euo pipefail
results=$1 track=$2
submit() {  # label, link, description
  gcrl-bench submit "$results" --track "$track" --agent "$1" --name "$1" --force \
    --authors "gcrl-bench (built-in baseline)" --link "$2" --description "$3"
}
her=https://arxiv.org/abs/1707.01495 mher=https://arxiv.org/abs/2102.12962
retrace=https://arxiv.org/abs/1606.02647 wgcsl=https://arxiv.org/abs/2202.04478
brmher=https://github.com/BR-MHER/BR-MHER
submit her "$her" "HER on TD3: the one-step target, future relabelling with p = 0.8."
submit mher-n3 "$mher" "MHER: the uncorrected n-step target (n = 3)."
submit mher-lambda-n3 "$mher" "MHER(lambda): the lambda-weighted mean of the 1- to n-step targets (lambda = 0.7, n = 3)."
submit mmher-n3 "$mher" "MMHER: n - 1 steps imagined with a learned model, mixed with the one-step target (alpha = 0.5, n = 3)."
submit is-mher-n3 "$retrace" "IS-MHER: n-step targets with Retrace(lambda) importance weights (lambda = 0.7, n = 3)."
submit tmher-lambda-n3 "$brmher" "TMHER(lambda): MHER(lambda) cut where the relabelled goal is first reached (BR-MHER's truncation alone, n = 3)."
submit qr-mher-n3 "$brmher" "QR-MHER: MHER(lambda) with the asymmetric expectile-Huber loss, rho = 0.75 (BR-MHER's loss alone, n = 3)."
submit br-mher-n3 "$brmher" "BR-MHER: truncated MHER(lambda) with the asymmetric expectile-Huber loss (rho = 0.75, n = 3)."
submit wgcsl "$wgcsl" "WGCSL: weighted goal-conditioned supervised learning, no TD3 actor."
