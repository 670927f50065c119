#!/usr/bin/env bash
# What the operator view costs the SLAM (issue 20's target: with 10 clients
# on loopback, the median time per frame rises by <= 5 %): `firebot slam`
# on one simulated drive, alternately without --serve and with --serve and
# 10 clients reading the event stream (curl), ROUNDS times each, in one run
# on one machine; prints each run's median ms per frame and the ratio of the
# medians of the two groups.
# Usage: scripts/view_load.sh [FIREBOT] [FRAMES] [ROUNDS]
set -euo pipefail
firebot=${1:-build/release/firebot}
frames=${2:-400}
rounds=${3:-3}
clients=${CLIENTS:-10}
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null; rm -rf "$work"' EXIT

"$firebot" simulate --preset garage-warm --frames "$frames" --out "$work/seq" --quiet
median() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['timing']['median_ms_per_frame'])" "$1"; }

plain=() served=()
run_plain() {
  "$firebot" slam --dataset "$work/seq" --out "$work/plain" --quiet --no-eval
  plain+=("$(median "$work/plain/slam.json")")
}
run_served() {
  local port=$((20000 + RANDOM % 20000)) slam_pid c
  "$firebot" slam --dataset "$work/seq" --out "$work/served" --quiet --no-eval --serve --bind "127.0.0.1:$port" \
    --linger 0 2>"$work/served.log" &
  slam_pid=$!
  for _ in $(seq 1 100); do curl -s -o /dev/null "http://127.0.0.1:$port/api/info" && break; sleep 0.05; done
  # Clients that read and discard (curl's own output handling would be
  # measured as the SLAM's time: they share its cores here).
  rm -f "$work"/client*.txt
  for c in $(seq 1 "$clients"); do
    curl -sN -o /dev/null -w "%{size_download}\n" "http://127.0.0.1:$port/api/events" >"$work/client$c.txt" 2>/dev/null &
  done
  wait "$slam_pid"
  sleep 0.5
  bytes=$({ cat "$work"/client*.txt 2>/dev/null || true; } | awk '{s += $1} END {print s + 0}')
  served+=("$(median "$work/served/slam.json")")
}
# The order alternates, so neither kind always runs on a warmer machine.
for round in $(seq 1 "$rounds"); do
  if ((round % 2)); then run_plain; run_served; else run_served; run_plain; fi
  echo "round $round: without view ${plain[-1]} ms, with the view + $clients clients ${served[-1]} ms (clients got $((bytes / 1024)) KiB)"
done
python3 - "${plain[*]}" "${served[*]}" "$clients" <<'PY'
import statistics, sys
plain = [float(v) for v in sys.argv[1].split()]
served = [float(v) for v in sys.argv[2].split()]
p, s = statistics.median(plain), statistics.median(served)
print(f"median ms per frame: without {p:.2f}, with the view and {sys.argv[3]} clients {s:.2f}: ratio {s / p:.3f}")
PY
