#!/usr/bin/env bash
# The operator view's tests against the mock server (no C++ server needed):
# the unit tests of the page's parsers, then the browser test in offline,
# live and bigmap mode, each against its own mock on a free loopback port.
#   bash tests/web/run_mock_tests.sh
# Needs web/node_modules (cd web && npm ci). Exit 0: all passed, 1: a test
# failed, 77: skipped (no node_modules, or no chromium for the browser tests).
# BIGMAP_POINTS (default 1000000) and MAX_LOAD_MS (default 3000) size the bigmap test.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
work=$(mktemp -d)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done
  rm -rf "$work"
}
trap cleanup EXIT

if [ ! -d "$root/web/node_modules/three" ]; then
  echo "SKIP web tests: web/node_modules is missing (cd web && npm ci)"
  exit 77
fi

# Starts a mock with the given options; sets $port once it listens.
start_mock() {
  local log="$work/mock.${#pids[@]}.log"
  node "$here/mock_server.mjs" --port 0 "$@" > "$log" 2>&1 &
  pids+=($!)
  for _ in $(seq 50); do
    port=$(sed -n 's|^mock: listening on http://127.0.0.1:\([0-9]*\)/.*|\1|p' "$log")
    [ -n "$port" ] && return 0
    sleep 0.1
  done
  echo "mock did not start: $(cat "$log")"
  return 1
}

passed=0 failed=0 skipped=0
record() { # name rc
  case "$2" in
    0) passed=$((passed + 1)) ;;
    77) skipped=$((skipped + 1)); echo "SKIP $1" ;;
    *) failed=$((failed + 1)); echo "FAILED $1 (exit $2)" ;;
  esac
}

node --test "$here/unit_test.mjs"; record unit $?

node "$here/make_run_dir.mjs" "$work/run" --points 20000 > /dev/null
mkdir -p "$work/big"
node "$here/make_ply.mjs" "$work/big/map.ply" "${BIGMAP_POINTS:-1000000}" > /dev/null
cp "$work/run/trajectory.tum" "$work/run/slam.json" "$work/big/"

start_mock --offline "$work/run" && node "$here/view_test.mjs" --mode offline --url "http://127.0.0.1:$port/" --expect-points 20000
record offline $?
start_mock --live && node "$here/view_test.mjs" --mode live --url "http://127.0.0.1:$port/" --seconds 5 --min-rate 4 --max-latency-ms 250
record live $?
start_mock --offline "$work/big" && node "$here/view_test.mjs" --mode bigmap --url "http://127.0.0.1:$port/" --expect-points "${BIGMAP_POINTS:-1000000}" --max-load-ms "${MAX_LOAD_MS:-3000}"
record bigmap $?

echo "web: $passed passed, $failed failed, $skipped skipped"
[ "$failed" -gt 0 ] && exit 1
[ "$passed" -eq 0 ] && exit 77
exit 0
