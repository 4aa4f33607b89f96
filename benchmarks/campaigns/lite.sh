#!/usr/bin/env bash
# The lite track's reference runs: the nine built-ins on FetchPickAndPlace at the study's
# protocol for 10 epochs, seeds 111 to 555 (45 runs, about 15 h with two at a time on 2 cores).
# They run from a frozen clone of one commit, with their results, outside this checkout, so that
# work on main neither splits the records between versions nor loses them. A clone, not a git
# worktree: a worktree's link to this checkout breaks when the checkout is laid anew, and a run
# would then record no commit.
#
#   bash benchmarks/campaigns/lite.sh start     # build the frozen install if missing; run in
#                                               # the background (finished runs are skipped, an
#                                               # interrupted one resumes from its last epoch)
#   bash benchmarks/campaigns/lite.sh collect   # copy finished runs' records (no checkpoints)
#                                               # into benchmarks/results/lite, to commit
#   bash benchmarks/campaigns/lite.sh status    # epochs done per run
set -euo pipefail
commit=2b58fb4e94ea84c127bdbfc9f0f3694de0df2f8a
place=${CAMPAIGN_DIR:-/work/campaign}
code=$place/code results=$place/results
here="$(cd "$(dirname "$0")/../.." && pwd)"
records=$here/benchmarks/results/lite
command=(run --agent all --task FetchPickAndPlace --budget paper --set epochs=10 --seeds 5
  --jobs 2 --out "$results" --no-report)

build() {
  if [ ! -x "$code/.venv/bin/gcrl-bench" ]; then
    rm -rf "$code"
    git clone -q "$here" "$code"
    git -C "$code" checkout -q "$commit"
    python3.11 -m venv "$code/.venv"
    "$code/.venv/bin/pip" install -q torch==2.13.0 -e "$code[bench]"
  fi
  test "$(git -C "$code" rev-parse HEAD)" = "$commit"
}

case ${1:-} in
  start)
    build
    mkdir -p "$results"
    nohup "$code/.venv/bin/gcrl-bench" "${command[@]}" >>"$place/campaign.log" 2>&1 &
    echo "started (pid $!); log: $place/campaign.log"
    ;;
  collect)
    for final in "$results"/runs/*/*/seed*/final.json; do
      [ -e "$final" ] || continue
      run=${final%/final.json} target=$records/${run#"$results"/}
      mkdir -p "$target"
      cp "$run"/config.json "$run"/epochs.json "$run"/progress.csv "$run"/final.json "$target"/
    done
    cp "$results/gcrl-bench.json" "$records/"
    # when each run finished (its final.json's time), which the frozen code's records lack
    python3 - "$results" "$records" "$commit" <<'PY'
import datetime, json, pathlib, sys
results, records, commit = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]), sys.argv[3]
runs = []
for final in sorted(results.glob("runs/*/*/seed*/final.json")):
    config = json.loads((final.parent / "config.json").read_text())
    finished = datetime.datetime.fromtimestamp(final.stat().st_mtime, datetime.timezone.utc)
    runs.append({
        "run": str(final.parent.relative_to(results / "runs")),
        "finished": finished.isoformat(timespec="seconds"),
        "cpu": config["cpu"],
        "commit": config["code"]["commit"],
    })
manifest = {"commit": commit, "command": "bash benchmarks/campaigns/lite.sh start", "runs": runs}
(records / "campaign.json").write_text(json.dumps(manifest, indent=1) + "\n")
PY
    echo "$(find "$records/runs" -name final.json | wc -l) finished runs in $records"
    ;;
  status)
    for epochs in "$results"/runs/*/*/seed*/epochs.json; do
      [ -e "$epochs" ] || continue
      run=${epochs%/epochs.json}
      done_=$(python3 -c "import json,sys; print(len(json.load(open(sys.argv[1]))['epochs']))" "$epochs")
      echo "${run#"$results"/runs/} $done_/10$([ -e "$run/final.json" ] && echo ' finished')"
    done
    ;;
  *) echo "usage: $0 start | collect | status" >&2; exit 2 ;;
esac
