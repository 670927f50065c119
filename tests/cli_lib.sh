# Shared by the end-to-end CLI test scripts (source it after `set -uo pipefail`):
# a work folder removed at exit, pass/fail counters, expect_ok, expect_exit, json_check.
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
passes=0

pass() { passes=$((passes + 1)); echo "ok   - $1"; }
fail() { failures=$((failures + 1)); echo "FAIL - $1"; }

# expect_ok NAME CMD...: exit 0
expect_ok() {
  local name=$1; shift
  if "$@" >"$work/out" 2>"$work/err"; then pass "$name"; else fail "$name (exit $?): $(cat "$work/err")"; fi
}
# expect_exit NAME CODE CMD...: the exit code is CODE
expect_exit() {
  local name=$1 code=$2; shift 2
  "$@" >"$work/out" 2>"$work/err"
  local rc=$?
  if [[ $rc == "$code" ]]; then pass "$name"; else fail "$name (exit $rc, expected $code): $(tail -3 "$work/err")"; fi
}
json_check() {  # json_check FILE PYTHON-EXPRESSION-ON-d
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(0 if ($2) else 1)" "$1"
}
