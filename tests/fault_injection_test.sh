#!/usr/bin/env bash
# Faults injected into long runs (FIREBOT_FAULTS, core/fault_injection.h):
# `firebot bench` and `firebot slam` meet a frozen, a flat and a dropped pair
# and carry on; an exception inside a plugin and SIGINT/SIGTERM end them with
# the documented exit code (2, 130, 143) and a valid run file that says
# "completed": false and keeps what was done.
# Usage: fault_injection_test.sh path/to/firebot
set -uo pipefail
firebot=$1
source "$(dirname "$0")/cli_lib.sh"

# check NAME FILE PYTHON-EXPRESSION-ON-d
check() {
  if json_check "$2" "$3"; then pass "$1"; else fail "$1: $3 is false in $2"; fi
}

seq="$work/garage"
"$firebot" simulate --preset garage-hot --frames 40 --out "$seq" --quiet || { echo "FAIL - simulate"; exit 1; }
bench=(bench --dataset "$seq" --pipelines FAST-BRIEF ORB --quiet)
slam=(slam --dataset "$seq" --deterministic --no-eval --quiet)

# ---- the variable itself ----------------------------------------------------
FIREBOT_FAULTS="freeze@3" expect_exit "a malformed FIREBOT_FAULTS is an input error" 1 "$firebot" "${bench[@]}" --out "$work/x.json"
grep -q 'FIREBOT_FAULTS: "freeze@3": unknown fault "freeze"' "$work/err" && pass "... naming the variable and the item" ||
  fail "message: $(cat "$work/err")"
[[ ! -e "$work/x.json" ]] && pass "... before any output" || fail "a run file was written"

# ---- bench --------------------------------------------------------------------
expect_ok "bench: without faults" "$firebot" "${bench[@]}" --out "$work/bench-clean.json"
clean_frozen=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['datasets'][0]['frozen_skipped'])" "$work/bench-clean.json")
FIREBOT_FAULTS="frozen@5,flat@9,drop@12" expect_exit "bench: frozen, flat and dropped pairs" 0 \
  "$firebot" "${bench[@]}" --out "$work/bench-ok.json"
grep -q "warning: FIREBOT_FAULTS is set, injecting: frozen@5 flat@9 drop@12" "$work/err" && pass "... the faults are announced" ||
  fail "no warning: $(cat "$work/err")"
check "... completed, the dropped pair not selected" "$work/bench-ok.json" \
  "d['completed'] and d['datasets'][0]['pairs_selected'] == 39"
check "... the frozen pair skipped (one more than without faults)" "$work/bench-ok.json" \
  "d['datasets'][0]['frozen_skipped'] == $clean_frozen + 1"

FIREBOT_FAULTS="throw@20" expect_exit "bench: an exception inside a plugin is exit 2" 2 \
  "$firebot" "${bench[@]}" --out "$work/bench-throw.json"
grep -q "injected fault" "$work/err" && pass "... the exception is reported" || fail "message: $(cat "$work/err")"
check "... run file: not completed, the error, the pairs before it measured" "$work/bench-throw.json" \
  "not d['completed'] and 'injected fault' in d['error'] and 0 < d['datasets'][0]['pairs_used'] < 20 and len(d['results']) == 2"
expect_ok "... and firebot report reads it" "$firebot" report "$work/bench-throw.json" --out "$work/report-throw"

for sig in sigint:130:2 sigterm:143:15; do
  IFS=: read -r name code number <<<"$sig"
  FIREBOT_FAULTS="$name@18" expect_exit "bench: $name ends with exit $code" "$code" \
    "$firebot" "${bench[@]}" --out "$work/bench-$name.json"
  check "... run file: not completed, interrupted_by_signal $number, the pairs before it measured" "$work/bench-$name.json" \
    "not d['completed'] and d['interrupted_by_signal'] == $number and 0 < d['datasets'][0]['pairs_used'] <= 18"
done
expect_ok "... and firebot report reads it" "$firebot" report "$work/bench-sigint.json" --out "$work/report-sigint"

# ---- slam ---------------------------------------------------------------------
expect_ok "slam: without faults" "$firebot" "${slam[@]}" --out "$work/slam-clean"
clean_frozen=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['totals']['frozen'])" "$work/slam-clean/slam.json")
FIREBOT_FAULTS="frozen@5,flat@9,drop@12" expect_exit "slam: frozen, flat and dropped pairs" 0 \
  "$firebot" "${slam[@]}" --out "$work/slam-ok"
check "... completed, 39 frames, the injected frozen one seen" "$work/slam-ok/slam.json" \
  "d['completed'] and len(d['frames']) == 39 and d['totals']['frozen'] == $clean_frozen + 1"

FIREBOT_FAULTS="throw@20" expect_exit "slam: an exception inside a plugin is exit 2" 2 \
  "$firebot" "${slam[@]}" --out "$work/slam-throw"
check "... slam.json: not completed, the error" "$work/slam-throw/slam.json" \
  "not d['completed'] and 'injected fault' in d['error']"
[[ -s "$work/slam-throw/trajectory.tum" && $(wc -l <"$work/slam-throw/trajectory.tum") -ge 10 ]] &&
  pass "... the trajectory so far is written" || fail "trajectory.tum missing or short"

FIREBOT_FAULTS="sigterm@25" expect_exit "slam: SIGTERM ends with exit 143" 143 "$firebot" "${slam[@]}" --out "$work/slam-term"
check "... slam.json: not completed, interrupted_by_signal 15, stopped before pair 25" "$work/slam-term/slam.json" \
  "not d['completed'] and d['interrupted_by_signal'] == 15 and 10 <= len(d['frames']) <= 25"

echo "fault injection: $passes passed, $failures failed"
((failures == 0))
