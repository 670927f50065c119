#!/usr/bin/env bash
# Sweeps on one machine (issue 21): `firebot sweep --emit shell` on a tiny
# simulated sweep (2 seeds, a 3-shard benchmark with a grid, 2 SLAM seeds),
# the merged run against the unsharded run (metrics equal, timings aside),
# resuming after a killed shard (only it runs again), the report's spread
# over seeds, and the refusals of malformed sweep files and shard sets.
# Usage: sweep_test.sh path/to/firebot
set -uo pipefail
firebot=$1
source "$(dirname "$0")/cli_lib.sh"

expect_error() {  # NAME PATTERN CMD...: non-zero exit and PATTERN in stderr
  local name=$1 pattern=$2; shift 2
  "$@" >"$work/out" 2>"$work/err"
  local rc=$?
  if [[ $rc -ne 0 ]] && grep -q -- "$pattern" "$work/err"; then pass "$name"
  else fail "$name (exit $rc, stderr: $(cat "$work/err"))"; fi
}

# The metrics of two run files, timings aside, compared result by result.
same_metrics() {  # A.json B.json
  python3 - "$1" "$2" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
timing = {"time_ms", "fps", "speed_ratio"}
def strip(run):
    rows = [({k: v for k, v in r["metrics"].items() if k not in timing},
             {k: v for k, v in r.items() if k != "metrics"}) for r in run["results"]]
    sets = [{k: v for k, v in d.items() if k not in ("wall_s", "timed_s", "overhead_share", "path")}
            for d in run["datasets"]]
    return rows, sets
sys.exit(0 if strip(a) == strip(b) and len(a["results"]) > 0 else 1)
PY
}

cat >"$work/sweep.json" <<'JSON'
{"schema": "firebot.sweep/1", "name": "tiny-sweep",
 "simulate": {"presets": ["tiny"], "seeds": [1, 2], "frames": 16},
 "bench": {"pipelines": ["ORB", "GFTT-BRIEF"], "shards": 3, "block_pairs": 4,
           "grid": [{"pipeline": "ORB", "param": "extractor.params.nFeatures", "values": [400]}]},
 "slam": {"seeds": [1, 2], "frames": 16}}
JSON
expect_ok "sweep --emit shell writes the task scripts" "$firebot" sweep "$work/sweep.json" --emit shell --out "$work/s"
grep -q "3 bench and 4 slam task" "$work/out" && pass "sweep: 2 simulate, 3 bench shards, 4 SLAM runs" \
  || fail "sweep summary: $(cat "$work/out")"
[[ $(bash "$work/s/tasks.sh" count bench) == 3 && $(bash "$work/s/tasks.sh" pending simulate) == "0,1" ]] \
  && pass "tasks.sh counts and lists the pending tasks" || fail "tasks.sh count/pending"

# Shard 1 is killed by SIGTERM at its fifth pair: its task fails, its file
# says "completed": false, and only it stays pending.
bash "$work/s/tasks.sh" run simulate 0 >/dev/null 2>&1
bash "$work/s/tasks.sh" run simulate 1 >/dev/null 2>&1
bash "$work/s/tasks.sh" run bench 0 >/dev/null 2>&1
bash "$work/s/tasks.sh" run bench 2 >/dev/null 2>&1
FIREBOT_FAULTS=sigterm@4 bash "$work/s/tasks.sh" run bench 1 >/dev/null 2>&1
rc=$?
killed="$work/s/runs/thesis-ORB.nFeatures=400/shard-1-of-3.json"
[[ $rc == 143 && $(bash "$work/s/tasks.sh" pending bench) == 1 ]] && json_check "$killed" "d['completed'] is False" \
  && pass "a shard killed by SIGTERM fails its task (143), keeps a partial file and alone stays pending" \
  || fail "killed shard: exit $rc, pending $(bash "$work/s/tasks.sh" pending bench)"
expect_exit "finish refuses while tasks are pending" 1 bash "$work/s/tasks.sh" finish
grep -q "not done: bench task 1" "$work/err" && pass "finish names the missing shard" || fail "finish: $(cat "$work/err")"
expect_ok "run_all.sh resumes the sweep" env JOBS=2 bash "$work/s/run_all.sh"
grep -q "skip: simulate" "$work/s/logs/simulate-0.log" && grep -q "skip: bench" "$work/s/logs/bench-0.log" \
  && ! grep -q "skip" "$work/s/logs/bench-1.log" \
  && pass "resume: done tasks skipped, the killed shard run again" || fail "resume logs: $(cat "$work/s/logs/bench-1.log")"

run="$work/s/runs/thesis-ORB.nFeatures=400/run.json"
json_check "$run" "d['completed'] and len(d['shards'])==3 and d['results'][0]['pipeline']=='ORB [nFeatures=400]' and d['datasets'][0]['pairs_selected']==16" \
  && pass "merged run: 3 shards, the grid point's pipeline, 16 pairs" || fail "merged run: $(head -c 400 "$run")"
"$firebot" bench --dataset "$work/s/data/tiny-s1" --dataset "$work/s/data/tiny-s2" \
  --config "$work/s/configs/thesis-ORB.nFeatures=400.json" --pipelines "ORB [nFeatures=400],GFTT-BRIEF" \
  --shard-block 4 --quiet --out "$work/single.json" >/dev/null 2>&1
same_metrics "$run" "$work/single.json" && pass "merged shards equal the unsharded run (metrics)" \
  || fail "merged and single runs differ"
json_check "$work/s/report/spread.json" "len(d['bench'])==2 and d['bench'][0]['group']=='tiny' and d['bench'][0]['metrics']['recall']['n']==2 and len(d['slam'])==2" \
  && pass "report: spread over the 2 seeds for both pipelines and both SLAM groups" || fail "spread.json: $(head -c 300 "$work/s/report/spread.json")"
grep -q "Spread over seeds" "$work/s/report/report.md" && pass "report.md has the spread section" || fail "no spread section"

# Frozen pairs at a block start (pair 4) and inside one (pair 9): a shard that
# starts at a block first prepares the pair before it, so frozen detection
# sees what the single run sees.
seq1="$work/s/data/tiny-s1"
FIREBOT_FAULTS=frozen@4,frozen@9 "$firebot" bench --dataset "$seq1" --pipelines ORB,GFTT-BRIEF --quiet \
  --out "$work/frozen-single.json" >/dev/null 2>&1
for i in 0 1 2; do
  FIREBOT_FAULTS=frozen@4,frozen@9 "$firebot" bench --dataset "$seq1" --pipelines ORB,GFTT-BRIEF --quiet \
    --shard $i/3 --shard-block 4 --out "$work/frozen-$i.json" >/dev/null 2>&1
done
"$firebot" merge "$work"/frozen-{2,0,1}.json --out "$work/frozen-merged.json" >/dev/null 2>&1
json_check "$work/frozen-merged.json" "d['datasets'][0]['frozen_skipped']==2 and d['datasets'][0]['pairs_used']==14" \
  && same_metrics "$work/frozen-merged.json" "$work/frozen-single.json" \
  && pass "frozen pairs at and inside a block: the merge skips the same 2 pairs as the single run" \
  || fail "frozen pairs: $(head -c 300 "$work/frozen-merged.json")"

# Merge refusals through the CLI.
shards=("$work"/s/runs/thesis-ORB.nFeatures=400/shard-*-of-3.json)
expect_error "merge: a missing shard is named" "shard(s) 2 of 3 missing" "$firebot" merge "${shards[0]}" "${shards[1]}" --out "$work/m.json"
[[ ! -e $work/m.json ]] && pass "merge: nothing written on a refusal" || fail "merge wrote a file on a refusal"
expect_error "merge: a duplicated shard is named" "given twice" "$firebot" merge "${shards[@]}" "${shards[0]}" --out "$work/m.json"
expect_error "merge: a run file that is not a shard" "not a shard" "$firebot" merge "$work/single.json" --out "$work/m.json"
expect_error "merge --validate: a truncated shard names the file" "shard-0-of-3.json" \
  bash -c "head -c 300 '${shards[0]}' >'$work/shard-0-of-3.json' && '$firebot' merge --validate '$work/shard-0-of-3.json'"

# Malformed sweep files: named, with the key.
echo '{"schema": "firebot.sweep/1", "bench": {}, "datasets": ["nowhere"]}' >"$work/bad1.json"
expect_error "sweep: a missing dataset folder" "no folder" "$firebot" sweep "$work/bad1.json" --out "$work/b"
echo '{"schema": "firebot.sweep/1", "simulate": {"presets": ["tiny"]}, "bench": {"shard": 3}}' >"$work/bad2.json"
expect_error "sweep: an unknown key" "bad2.json: bench" "$firebot" sweep "$work/bad2.json" --out "$work/b"
echo '{"schema": "firebot.sweep/1", "simulate": {"presets": ["tiny"]}, "bench": {"grid": [{"pipeline": "NOPE", "param": "x", "values": [1]}]}}' >"$work/bad3.json"
expect_error "sweep: a grid on a pipeline the config lacks" "NOPE" "$firebot" sweep "$work/bad3.json" --out "$work/b"
echo '{"schema": "firebot.sweep/1", "simulate": {"presets": ["tiny"]}}' >"$work/bad4.json"
expect_error "sweep: nothing to run" "neither" "$firebot" sweep "$work/bad4.json" --out "$work/b"
echo '{"schema": "firebot.sweep/1", ' >"$work/bad5.json"
expect_error "sweep: malformed JSON names the file" "bad5.json" "$firebot" sweep "$work/bad5.json" --out "$work/b"
mkdir -p "$work/a/seq" "$work/b/seq"
echo '{"schema": "firebot.sweep/1", "datasets": ["a/seq", "b/seq"], "bench": {}}' >"$work/bad6.json"
expect_error "sweep: two datasets of one folder name" "two datasets named" "$firebot" sweep "$work/bad6.json" --out "$work/b"
mkdir -p "$work/c1" "$work/c2" && cp "$work/s/configs/"*.json "$work/c1/x.json" && cp "$work/c1/x.json" "$work/c2/x.json"
echo '{"schema": "firebot.sweep/1", "simulate": {"presets": ["tiny"]}, "bench": {"configs": ["c1/x.json", "c2/x.json"]}}' >"$work/bad7.json"
expect_error "sweep: two configs of one file name" "two runs would write" "$firebot" sweep "$work/bad7.json" --out "$work/b"
expect_error "sweep: --emit takes slurm or shell" "emit" "$firebot" sweep "$work/sweep.json" --emit pbs --out "$work/b"
expect_error "bench --shard: a malformed spec" "expected I/N" "$firebot" bench --dataset "$work/s/data/tiny-s1" --shard 3/3 --out "$work/x.json"
expect_error "slam --shard needs --runs" "go with --runs" "$firebot" slam --dataset "$work/s/data/tiny-s1" --shard 0/2

echo "sweep tests: $passes passed, $failures failed"
((failures == 0))
