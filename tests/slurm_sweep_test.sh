#!/usr/bin/env bash
# A sweep through a real Slurm (issue 21): a single-node cluster started on
# localhost in a temporary folder (tests/slurm/local_slurm.sh), a tiny sweep
# emitted with --emit slurm (a simulated sequence, a 4-shard benchmark, a
# SLAM run) submitted by its submit.sh as sbatch arrays with dependencies,
# and the merged run checked against the same benchmark run locally.
# Skips (exit 77) where Slurm is not installed or cannot start here, saying
# why; scripts/test.sh installs it (local_slurm.sh install).
# Usage: slurm_sweep_test.sh path/to/firebot
set -uo pipefail
firebot=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
here=$(cd "$(dirname "$0")" && pwd)
source "$here/cli_lib.sh"

for cmd in sbatch scontrol slurmctld slurmd munged; do
  command -v "$cmd" >/dev/null || { echo "SKIP: '$cmd' not found (bash $here/slurm/local_slurm.sh install)"; exit 77; }
done
cluster="$work/cluster"
trap 'bash "$here/slurm/local_slurm.sh" stop "$cluster" >/dev/null 2>&1; rm -rf "$work"' EXIT
if ! started=$(bash "$here/slurm/local_slurm.sh" start "$cluster" 2>"$work/start.err"); then
  echo "SKIP: a local Slurm cannot start on this machine:"; tail -5 "$work/start.err"; exit 77
fi
eval "$started"
echo "cluster up: $SLURM_CONF"

cat >"$work/sweep.json" <<'JSON'
{"schema": "firebot.sweep/1", "name": "firebot-ci",
 "simulate": {"presets": ["tiny"], "seeds": [7], "frames": 20},
 "bench": {"pipelines": ["ORB", "GFTT-BRIEF", "FAST-BRIEF"], "shards": 4, "block_pairs": 4},
 "slam": {"frames": 20},
 "slurm": {"time": "00:10:00", "mem_per_cpu": ""}}
JSON
expect_ok "sweep --emit slurm" "$firebot" sweep "$work/sweep.json" --emit slurm --out "$work/s"
expect_ok "submit.sh submits the arrays" bash "$work/s/submit.sh"
grep -q "simulate array .* (tasks 0)" "$work/err" && grep -q "bench array .* (tasks 0,1,2,3)" "$work/err" \
  && grep -q "slam array" "$work/err" && grep -q "merge + report" "$work/out" \
  && pass "submitted: simulate, bench (4 tasks) and slam arrays and the finish job" || fail "submit output: $(cat "$work/out" "$work/err")"
finish=$(cat "$work/s/finish_job_id")

# Wait for the finish job (no accounting here: its state from scontrol while it is known).
state=""
for ((i = 0; i < 600; i++)); do
  [[ -s $work/s/report/report.md ]] && break
  state=$(scontrol show job "$finish" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2)
  [[ $state == FAILED || $state == CANCELLED ]] && break
  sleep 0.5
done
if [[ -s $work/s/report/report.md ]]; then pass "the finish job merged the shards and wrote the report"
else fail "no report after 300 s (finish job $finish: ${state:-gone}): $(tail -5 "$work/s/logs/finish.log" 2>&1)"; fi
run="$work/s/runs/thesis/run.json"
json_check "$run" "d['completed'] and len(d['shards'])==4 and all(s['host'] for s in d['shards'])" \
  && pass "merged run of 4 shards, each with its host" || fail "merged run: $(head -c 300 "$run" 2>&1)"
[[ -f $work/s/slam/default/tiny-s7/slam.json ]] && pass "the SLAM array task wrote its run" || fail "no SLAM output"

"$firebot" bench --dataset "$work/s/data/tiny-s7" --pipelines ORB,GFTT-BRIEF,FAST-BRIEF --quiet --out "$work/local.json" >/dev/null 2>&1
python3 - "$run" "$work/local.json" <<'PY' && pass "Slurm's merged run equals the local run (every metric but timings)" || fail "merged and local runs differ"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
timing = {"time_ms", "fps", "speed_ratio"}
metrics = lambda run: [(r["pipeline"], {k: v for k, v in r["metrics"].items() if k not in timing}) for r in run["results"]]
sys.exit(0 if metrics(a) == metrics(b) and len(a["results"]) == 3 else 1)
PY

# Resume: a lost shard is the only task submitted again, and the finish job merges anew.
rm "$work/s/runs/thesis/shard-2-of-4.json" "$work/s/report/report.md"
expect_ok "submit.sh again after a lost shard" bash "$work/s/submit.sh"
grep -q "bench array .* (tasks 2)$" "$work/err" && ! grep -q "simulate array\|slam array" "$work/err" \
  && pass "resubmitting submits only the lost shard" || fail "resubmit: $(cat "$work/out" "$work/err")"
for ((i = 0; i < 600; i++)); do [[ -s $work/s/report/report.md ]] && break; sleep 0.5; done
[[ -s $work/s/report/report.md ]] && python3 - "$run" "$work/local.json" <<'PY' && pass "the resumed sweep merges to the same result" || fail "resumed sweep: $(tail -3 "$work/s/logs/finish.log")"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
timing = {"time_ms", "fps", "speed_ratio"}
metrics = lambda run: [(r["pipeline"], {k: v for k, v in r["metrics"].items() if k not in timing}) for r in run["results"]]
sys.exit(0 if metrics(a) == metrics(b) else 1)
PY

echo "slurm sweep tests: $passes passed, $failures failed"
((failures == 0))
