#!/usr/bin/env bash
# End-to-end tests of the firebot executable: exit codes, messages, outputs.
# Usage: cli_test.sh path/to/firebot
set -uo pipefail
firebot=$1
source "$(dirname "$0")/cli_lib.sh"

# expect_error NAME PATTERN CMD...: non-zero exit and PATTERN in stderr
expect_error() {
  local name=$1 pattern=$2; shift 2
  "$@" >"$work/out" 2>"$work/err"
  local rc=$?
  if [[ $rc -ne 0 ]] && grep -q -- "$pattern" "$work/err"; then pass "$name"
  else fail "$name (exit $rc, stderr: $(cat "$work/err"))"; fi
}

expect_ok "firebot --help" "$firebot" --help
grep -q "agc" "$work/out" && pass "--help lists agc" || fail "--help lists agc"
for sub in plugins agc calib make-tiny simulate train-freak image-stats realism merge sweep; do expect_ok "firebot $sub --help" "$firebot" "$sub" --help; done
# Usage errors (apps/usage.h): one "error:" line naming the word, the nearest
# valid name, and exit 64, whatever CLI11 would have said.
rc_of() { "$@" >"$work/out" 2>"$work/err"; echo $?; }
expect_usage() {  # expect_usage NAME PATTERN CMD...: exit 64 and PATTERN in stderr
  local name=$1 pattern=$2; shift 2
  local rc; rc=$(rc_of "$@")
  if [[ $rc -eq 64 ]] && grep -q -- "$pattern" "$work/err" && [[ $(wc -l <"$work/err") -eq 1 ]]; then pass "$name"
  else fail "$name (exit $rc, stderr: $(cat "$work/err"))"; fi
}
expect_usage "no subcommand" "error: a command is required" "$firebot"
expect_usage "a typo in a command suggests the command" "error: unknown command 'simulat' (did you mean 'simulate'?)" "$firebot" simulat --preset tiny --out "$work/x"
expect_usage "an unknown command lists the commands" "error: unknown command 'frobnicate' (commands: agc, bench" "$firebot" frobnicate
expect_usage "--help on an unknown command is that error" "error: unknown command 'frobnicate'" "$firebot" frobnicate --help
[[ ! -s "$work/out" ]] && pass "--help on an unknown command prints no help" || fail "--help on an unknown command printed: $(head -3 "$work/out")"
expect_usage "a typo in a nested command" "unknown command 'trian' of 'firebot vocab' (did you mean 'train'?)" "$firebot" vocab trian
expect_usage "a typo in an option suggests the option" "unknown option '--prest' for 'firebot simulate' (did you mean '--preset'?)" "$firebot" simulate --prest tiny --out "$work/x"
expect_usage "a top-level option typo" "unknown option '--verison' for 'firebot' (did you mean '--version'?)" "$firebot" --verison
expect_usage "missing required option" "--out" "$firebot" agc --dataset "$work/tiny16"
expect_usage "a value out of range" "frames" "$firebot" simulate --out "$work/x" --frames -3
expect_usage "an extra positional" "error: .*extra" "$firebot" plugins extra
expect_usage "a subcommand needing a subcommand" "error: .*see 'firebot vocab --help'" "$firebot" vocab
# The exit codes of the README's table, each run: 0, 1, 2, 64 here; 3 after the
# bench run below; 130 and 143 at the end (signals).
[[ $(rc_of "$firebot" plugins) -eq 0 ]] && pass "exit 0: done" || fail "exit 0"
[[ $(rc_of "$firebot" agc --dataset "$work/no_such_seq" --out "$work/x") -eq 1 ]] && pass "exit 1: a bad input" || fail "exit 1: $(cat "$work/err")"
[[ $(FIREBOT_TEST_INTERNAL_ERROR=1 rc_of "$firebot" plugins) -eq 2 ]] && grep -q "internal error (please report)" "$work/err" \
  && pass "exit 2: an internal error" || fail "exit 2: $(cat "$work/err")"
[[ $(rc_of "$firebot" simulat) -eq 64 ]] && pass "exit 64: a usage error" || fail "exit 64"

# firebot --version: the build, as the run files record it.
expect_ok "firebot --version" "$firebot" --version
for field in "^firebot 0\." "^git_commit: " "^build_type: Release" "^compiler: GCC" "^opencv: 4\." "^ceres: [0-9]" "^cpu: " "^simd: "; do
  grep -q "$field" "$work/out" && pass "--version has $field" || fail "--version lacks $field: $(cat "$work/out")"
done

# firebot completion: the script loads in bash and completes commands, options and values.
expect_ok "completion bash" "$firebot" completion bash
cp "$work/out" "$work/firebot.bash"
complete_words() {  # complete_words WORD...: COMPREPLY after the words (the last one being typed)
  bash -c 'source "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); _firebot; echo "${COMPREPLY[*]}"' _ "$work/firebot.bash" "$@"
}
[[ $(complete_words firebot simu) == "simulate" ]] && pass "completion: a subcommand" || fail "completion: subcommand: '$(complete_words firebot simu)'"
[[ $(complete_words firebot vocab tr) == "train" ]] && pass "completion: a nested subcommand" || fail "completion: nested: '$(complete_words firebot vocab tr)'"
[[ $(complete_words firebot simulate --pre) == "--preset" ]] && pass "completion: an option" || fail "completion: option: '$(complete_words firebot simulate --pre)'"
[[ $(complete_words firebot simulate --preset garage-h) == "garage-hot" ]] && pass "completion: a preset name" || fail "completion: preset"
complete_words firebot bench --pipelines "" | grep -qw "ORB-BRIEF" && pass "completion: pipeline names from thesis.json" || fail "completion: pipelines: '$(complete_words firebot bench --pipelines "")'"
complete_words firebot keypoints --extractors "" | grep -qw "surf" && pass "completion: extractor names from the registry" || fail "completion: extractors"
expect_ok "completion zsh" "$firebot" completion zsh
grep -q "bashcompinit" "$work/out" && pass "completion zsh uses bashcompinit" || fail "completion zsh"
expect_usage "completion of an unknown shell" "fish" "$firebot" completion fish

expect_ok "plugins (text)" "$firebot" plugins
grep -q "fast" "$work/out" && pass "plugins lists fast" || fail "plugins lists fast"
"$firebot" plugins --json >"$work/plugins.json" 2>"$work/err"
json_check "$work/plugins.json" "any(e['name']=='fast' and any(p['name']=='threshold' and p['default']==8 for p in e['params']) for e in d['extractors']) and d['matchers']" \
  && pass "plugins --json has fast.threshold = 8" || fail "plugins --json"

expect_ok "make-tiny 16-bit" "$firebot" make-tiny --out "$work/tiny16" --pairs 10
expect_ok "agc on tiny 16-bit" "$firebot" agc --dataset "$work/tiny16" --out "$work/agc16" --quiet
json_check "$work/agc16/agc.json" "d['schema']=='firebot.agc/1' and d['completed'] and len(d['frames'])==10 and sum(f['cam0']['frozen'] for f in d['frames'])==1 and d['frames'][0]['cam0']['high']<=40000 and d['frames'][0]['cam0']['masked_fraction']>0.05 and d['histogram']['total']==2*10*160*128" \
  && pass "agc.json: 10 frames, one frozen, I_pu capped, hot region masked, histogram complete" || fail "agc.json content"
n_previews=$(ls "$work/agc16/cam0/preview" | wc -l)
n_overlays=$(ls "$work/agc16/cam1/overlay" | wc -l)
[[ $n_previews -eq 10 && $n_overlays -eq 10 ]] && pass "10 previews and overlays per camera" || fail "previews: $n_previews overlays: $n_overlays"
expect_ok "agc with range and stride" "$firebot" agc --dataset "$work/tiny16" --out "$work/agc_sel" --first 2 --stride 3 --no-images --quiet
json_check "$work/agc_sel/agc.json" "[f['index'] for f in d['frames']]==[2,5,8]" && pass "selection 2,5,8" || fail "selection"

expect_ok "make-tiny 8-bit" "$firebot" make-tiny --out "$work/tiny8" --pairs 4 --bit-depth 8
expect_ok "agc on tiny 8-bit" "$firebot" agc --dataset "$work/tiny8" --out "$work/agc8" --quiet
json_check "$work/agc8/agc.json" "d['frames'][0]['cam0']['gain']==1.0 and d['frames'][0]['cam0']['high']==255" \
  && pass "8-bit passes through" || fail "8-bit agc.json"

echo '{"agc": {"upper_percent": 98.0}}' >"$work/good.json"
expect_ok "agc with a config" "$firebot" agc --dataset "$work/tiny16" --out "$work/agc_cfg" --config "$work/good.json" --no-images --quiet
json_check "$work/agc_cfg/agc.json" "d['config']['agc']['upper_percent']==98.0" && pass "config recorded" || fail "config recorded"
echo '{"agc": {"upper_percent": 98.0,' >"$work/bad.json"
expect_error "malformed config names the file" "bad.json: malformed JSON" "$firebot" agc --dataset "$work/tiny16" --out "$work/x" --config "$work/bad.json"
echo '{"agc": {"upper_percnt": 98.0}}' >"$work/unknown.json"
expect_error "unknown config key lists valid ones" "valid parameters" "$firebot" agc --dataset "$work/tiny16" --out "$work/x" --config "$work/unknown.json"
expect_error "missing dataset names the path" "error: .*/nonexistent" "$firebot" agc --dataset "$work/nonexistent" --out "$work/x"

# A corrupt PNG in the middle: error naming the file, partial agc.json kept.
victim=$(ls "$work/tiny16/mav0/cam1/data" | sort | sed -n 5p)
echo "garbage" >"$work/tiny16/mav0/cam1/data/$victim"
expect_error "corrupt PNG names the file" "$victim" "$firebot" agc --dataset "$work/tiny16" --out "$work/agc_bad" --quiet
expect_error "image-stats: corrupt PNG names the file" "$victim" "$firebot" image-stats --dataset "$work/tiny16" --stride 1 --quiet
json_check "$work/agc_bad/agc.json" "not d['completed'] and len(d['frames'])==4 and '$victim' in d['error']" \
  && pass "partial agc.json kept with 4 frames and the error" || fail "partial agc.json"

expect_ok "calib from the tiny dataset" "$firebot" calib --dataset "$work/tiny8" --out "$work/rect.yaml"
grep -q "P2" "$work/rect.yaml" && pass "rectification written" || fail "rectification written"
expect_error "calib needs exactly one source" "exactly one" "$firebot" calib --out "$work/r.yaml"

expect_ok "simulate tiny, 12 pairs" "$firebot" simulate --preset tiny --frames 12 --out "$work/sim" --quiet
expect_ok "agc on the simulated sequence" "$firebot" agc --dataset "$work/sim" --out "$work/agc_sim" --quiet --no-images
json_check "$work/agc_sim/agc.json" "len(d['frames'])==12 and d['completed']" && pass "simulated sequence loads" || fail "simulated sequence loads"
# --reuse keeps a folder that holds the same simulation, and rewrites one
# that holds another (no image of the longer drive left over).
cp -r "$work/sim" "$work/sim_reuse"
stamp=$(stat -c %Y "$work/sim_reuse/mav0/cam0/data.csv")
expect_ok "simulate --reuse, same options" "$firebot" simulate --preset tiny --frames 12 --out "$work/sim_reuse" --reuse
grep -q "already holds this simulation" "$work/out" && [[ $(stat -c %Y "$work/sim_reuse/mav0/cam0/data.csv") == "$stamp" ]] \
  && pass "simulate --reuse keeps an identical simulation" || fail "simulate --reuse same: $(cat "$work/out")"
expect_ok "simulate --reuse, other options" "$firebot" simulate --preset tiny --frames 5 --out "$work/sim_reuse" --reuse
grep -q "options differ: frames" "$work/out" && [[ $(ls "$work/sim_reuse/mav0/cam0/data" | wc -l) == 5 ]] \
  && pass "simulate --reuse rewrites another simulation" || fail "simulate --reuse other: $(cat "$work/out"); $(ls "$work/sim_reuse/mav0/cam0/data" | wc -l) images"
# firebot doctor: all well on a good sequence; a sequence with three problems lists all three.
expect_ok "doctor on the simulated sequence" "$firebot" doctor --out "$work/doctor_out" --dataset "$work/sim"
grep -q "doctor: all is well" "$work/out" && grep -q "ok    12 pairs, 16-bit" "$work/out" && grep -q "brief_pattern_v1.txt" "$work/out" \
  && pass "doctor: data files, 12 pairs, all well" || fail "doctor output: $(cat "$work/out")"
cp -r "$work/sim" "$work/sick"
sick_png=$(ls "$work/sick/mav0/cam0/data" | sort | sed -n 3p)
echo "garbage" >"$work/sick/mav0/cam0/data/$sick_png"
sick_right=$(ls "$work/sick/mav0/cam1/data" | sort | sed -n 7p)
grep -v "$sick_right" "$work/sick/mav0/cam1/data.csv" >"$work/sick/cam1.csv" && mv "$work/sick/cam1.csv" "$work/sick/mav0/cam1/data.csv"
python3 - "$work/sick/mav0/imu0/data.csv" <<'PY'
import sys
lines = open(sys.argv[1]).read().splitlines()
rows = [i for i, l in enumerate(lines) if l and not l.startswith('#')]
f = lines[rows[5]].split(','); f[3] = 'nan'; lines[rows[5]] = ','.join(f)
open(sys.argv[1], 'w').write('\n'.join(lines) + '\n')
PY
[[ $(rc_of "$firebot" doctor --out "$work/doctor_out" --dataset "$work/sick") -eq 1 ]] && pass "doctor: exit 1 on a damaged sequence" || fail "doctor: exit on a damaged sequence"
grep -q "FAIL.*$sick_png" "$work/out" && pass "doctor lists the corrupt image" || fail "doctor: corrupt image: $(cat "$work/out")"
grep -q "FAIL.*left image without a right image" "$work/out" && pass "doctor lists the unpaired image" || fail "doctor: unpaired: $(cat "$work/out")"
grep -q "FAIL.*imu0/data.csv.*NaN" "$work/out" && pass "doctor lists the NaN IMU sample" || fail "doctor: NaN: $(cat "$work/out")"
grep -q "doctor: 3 problems" "$work/out" && pass "doctor counts 3 problems" || fail "doctor count: $(tail -1 "$work/out")"

# An installed, then moved, prefix finds its data beside the binary (core/data_paths.h).
if cmake --install "$(dirname "$firebot")" --prefix "$work/prefix" >"$work/install.log" 2>&1; then
  mv "$work/prefix" "$work/moved"
  expect_ok "moved install: doctor" "$work/moved/bin/firebot" doctor --out "$work/doctor_out"
  grep -q "ok    $work/moved/share/firebot/features/plugins/data/brief_pattern_v1.txt" "$work/out" \
    && pass "moved install: data found under the moved prefix" || fail "moved install: data paths: $(cat "$work/out")"
  expect_ok "moved install: bench with BRIEF" "$work/moved/bin/firebot" bench --dataset "$work/sim" --pipelines GFTT-BRIEF --frames 2 --out "$work/moved_run.json" --quiet
  json_check "$work/moved_run.json" "d['completed'] and d['environment']['config_file'].startswith('$work/moved/share/firebot/')" \
    && pass "moved install: the bench read the moved configs/thesis.json" || fail "moved install: run file: $(head -c 400 "$work/moved_run.json")"
else
  fail "cmake --install: $(tail -5 "$work/install.log")"
fi

expect_error "unknown preset suggests the nearest" "unknown preset 'garage-hott' (did you mean 'garage-hot'?)" "$firebot" simulate --preset garage-hott --out "$work/sim_bad"

# firebot image-stats: statistics of the AGC output on the simulated sequence, then what a user can get wrong.
expect_ok "image-stats on the simulated sequence" "$firebot" image-stats --dataset "$work/sim" --stride 3 --json "$work/stats.json" --quiet
json_check "$work/stats.json" "d['schema']=='firebot.image-stats/1' and len(d['sequences'])==1 and d['sequences'][0]['frames']+d['sequences'][0]['frozen_skipped']==4 and d['sequences'][0]['stats']['spectrum_slope']['mean']<0 and d['sequences'][0]['stats']['temporal_noise']['n']>0 and d['sequences'][0]['stats']['temporal_noise_raw']['mean']>0" \
  && pass "image-stats JSON: 4 frames of 12 at stride 3, a falling spectrum, temporal noise in grey levels and counts" || fail "image-stats JSON: $(head -c 600 "$work/stats.json")"
expect_ok "image-stats prints a table with --right" "$firebot" image-stats --dataset "$work/sim" --stride 6 --right
[[ $(grep -c "^sim " "$work/out") -eq 2 ]] && grep -q "slope" "$work/out" && pass "image-stats: one row per camera" || fail "image-stats table: $(cat "$work/out")"
expect_error "image-stats: missing folder names the path" "error: .*/no_such_seq: sequence folder not found" "$firebot" image-stats --dataset "$work/no_such_seq"


# firebot bench (issue 5): a small run, then what a user can get wrong.
expect_ok "bench --help" "$firebot" bench --help
expect_ok "bench two pipelines on the simulated sequence" "$firebot" bench --dataset "$work/sim" --pipelines ORB,GFTT-BRIEF --frames 4 --out "$work/run.json" --quiet
json_check "$work/run.json" "d['schema']=='firebot.bench/1' and d['completed'] and len(d['results'])==2 and d['results'][0]['metrics']['true_precision'] is None and d['datasets'][0]['ground_truth']=='none'" \
  && pass "run file has both results, no ground truth" || fail "run file content"
expect_error "bench: unknown pipeline name lists the valid ones" "no pipeline named \"ORBB\" (did you mean 'ORB'?) (valid: SIFT" "$firebot" bench --dataset "$work/sim" --pipelines ORBB --out "$work/r.json"
echo '{"pipelines": [{"name": "X", "extractor": {"type": "orbb"}, "descriptor": {"type": "orb"}, "matcher": {"type": "bruteforce"}}]}' >"$work/plugin_typo.json"
expect_error "bench: a plugin name typo suggests the plugin" "unknown extractor 'orbb' (did you mean 'orb'?)" "$firebot" bench --dataset "$work/sim" --config "$work/plugin_typo.json" --out "$work/r.json"
# Exit 3: the run against a baseline whose match rates are far better.
python3 - "$work/run.json" "$work/better_baseline.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for r in d['results']: r['metrics']['match_rate']['mean'] += 0.5
json.dump(d, open(sys.argv[2], 'w'))
PY
[[ $(rc_of "$firebot" bench --dataset "$work/sim" --pipelines ORB,GFTT-BRIEF --frames 4 --out "$work/run_reg.json" --quiet --baseline "$work/better_baseline.json") -eq 3 ]] \
  && pass "exit 3: a regression against a baseline" || fail "exit 3: $(cat "$work/err")"
echo '{"pipelines": [{"name": "X", "extractor": {"type": "orb"}, "descriptor": {"type": "orb"}, "matchr": {"type": "bruteforce"}}]}' >"$work/typo.json"
expect_error "bench: config typo names the file and key" "typo.json.*unknown key \"matchr\"" "$firebot" bench --dataset "$work/sim" --config "$work/typo.json" --out "$work/r.json"
mkdir -p "$work/nopairs/mav0/cam0/data" "$work/nopairs/mav0/cam1/data"
printf '#timestamp [ns],filename\n' >"$work/nopairs/mav0/cam0/data.csv"
printf '#timestamp [ns],filename\n' >"$work/nopairs/mav0/cam1/data.csv"
expect_error "bench: dataset without pairs" "nopairs" "$firebot" bench --dataset "$work/nopairs" --pipelines ORB --out "$work/r.json"
expect_error "bench: corrupt PNG names the file" "$victim" "$firebot" bench --dataset "$work/tiny16" --pipelines ORB --out "$work/run_bad.json" --quiet
json_check "$work/run_bad.json" "not d['completed'] and '$victim' in d['error'] and d['datasets'][0]['error'] is not None" \
  && pass "partial run file kept with the error" || fail "partial run file"
expect_ok "report on the run file" "$firebot" report "$work/run.json" --out "$work/report"
[[ -s "$work/report/report.html" && -s "$work/report/report.md" ]] && grep -q "<svg" "$work/report/report.html" \
  && pass "report.html with plots and report.md written" || fail "report files"
echo '{"schema": "firebot.bench/1", "results": [' >"$work/broken_run.json"
expect_error "report: malformed run file names the file" "broken_run.json" "$firebot" report "$work/broken_run.json" --out "$work/report_bad"
expect_ok "realism on the run file" "$firebot" realism "$work/run.json" --image-stats "$work/stats.json" --markdown "$work/realism.md" --json "$work/realism.json" --quiet
json_check "$work/realism.json" "d['schema']=='firebot.realism/1' and d['datasets'][0]['compared']==2 and len(d['trends'])==4 and len(d['image_stats'])==1" \
  && grep -q "rows with recall and match rate within" "$work/realism.md" && pass "realism: two rows compared, trends, image statistics" || fail "realism output: $(head -c 600 "$work/realism.json")"
expect_error "realism: missing run file names it" "nothere_run.json" "$firebot" realism "$work/nothere_run.json"
expect_error "bench: --update-baseline needs --baseline" "needs --baseline" "$firebot" bench --dataset "$work/sim" --update-baseline --out "$work/r.json"

# firebot eval / eval-map: trajectory and map accuracy against the simulated sequence's ground truth.
expect_ok "eval --help" "$firebot" eval --help
expect_ok "eval-map --help" "$firebot" eval-map --help
mkdir -p "$work/est"
# The ground truth moved by 1 m in x with alternating +-1 cm in z: SE3 takes the metre, ATE keeps (about) the centimetre.
awk '!/^#/ && NF==8 {z = (n++ % 2) ? $4 - 0.01 : $4 + 0.01; printf "%s %.9f %s %.9f %s %s %s %s\n", $1, $2 + 1, $3, z, $5, $6, $7, $8}' \
  "$work/sim/groundtruth.tum" >"$work/est/est.tum"
expect_ok "eval against the dataset folder" "$firebot" eval "$work/est/est.tum" "$work/sim"
grep -q "ATE   rmse" "$work/out" && pass "eval prints the ATE" || fail "eval prints the ATE: $(cat "$work/out")"
json_check "$work/est/eval.json" "d['schema']=='firebot.eval/1' and d['associated']==12 and 0.004<=d['ate']['rmse']<=0.0101 and d['scene_file'].endswith('scene.json') and d['lateral_spread_m']<0.25 and set(d['rpe'])=={'1m','1s'}" \
  && pass "eval.json next to the estimate: 12 poses, ATE ~1 cm, scene found, short drive flagged" || fail "eval.json content: $(cat "$work/est/eval.json")"
python3 -c "import sys,xml.etree.ElementTree as E; r=E.parse(sys.argv[1]).getroot(); s=open(sys.argv[1]).read(); sys.exit(0 if r.tag.endswith('svg') and 'polyline' in s and 'pillar' in s else 1)" "$work/est/eval.svg" \
  && pass "eval.svg is well-formed with paths and the floor plan" || fail "eval.svg"
expect_ok "eval sim3, one delta, another folder" "$firebot" eval "$work/est/est.tum" "$work/sim/groundtruth.tum" --align sim3 --delta 0.2s --out "$work/eval_sim3" --quiet
json_check "$work/eval_sim3/eval.json" "d['alignment']['type']=='sim3' and list(d['rpe'])==['0.2s'] and d['rpe']['0.2s']['pairs']>0" \
  && pass "eval: sim3 and --delta recorded" || fail "eval sim3 content"
# The body (IMU) ground truth as a TUM body trajectory: the frame comes from the name, ATE 0.
awk -F, '!/^#/ {printf "%.9f %s %s %s %s %s %s %s\n", $1 / 1e9, $2, $3, $4, $6, $7, $8, $5}' \
  "$work/sim/mav0/state_groundtruth_estimate0/data.csv" >"$work/est/est_body.tum"
expect_ok "eval of a body trajectory" "$firebot" eval "$work/est/est_body.tum" "$work/sim" --out "$work/eval_body"
grep -q "eval: body frame (from the file name" "$work/out" && pass "eval names the body frame" || fail "eval frame line: $(cat "$work/out")"
json_check "$work/eval_body/eval.json" "d['frame']=='body' and d['groundtruth_file'].endswith('data.csv') and d['associated']>=50 and d['ate']['rmse']<1e-6" \
  && pass "eval --frame body (detected): against the ASL body ground truth" || fail "eval body: $(head -c 600 "$work/eval_body/eval.json")"
expect_error "eval: unknown frame" "frame" "$firebot" eval "$work/est/est.tum" "$work/sim" --frame imu
expect_error "eval: missing estimate names it" "error: .*nothere.tum: cannot open" "$firebot" eval "$work/nothere.tum" "$work/sim"
{ echo "# t x y z qx qy qz qw"; echo "1.0 0 0 0 0 0 0 1"; echo "2.0 0 0 0 0 0 1"; } >"$work/est/bad.tum"
expect_error "eval: malformed line names file and line" "bad.tum:3: expected 8" "$firebot" eval "$work/est/bad.tum" "$work/sim"
awk '!/^#/ {printf "%.9f %s %s %s %s %s %s %s\n", $1 + 100, $2, $3, $4, $5, $6, $7, $8}' "$work/sim/groundtruth.tum" >"$work/est/late.tum"
expect_error "eval: no association names both files" "late.tum: only 0 of its 12 poses.*groundtruth" "$firebot" eval "$work/est/late.tum" "$work/sim"
expect_error "eval: unknown alignment" "se3, sim3, none" "$firebot" eval "$work/est/est.tum" "$work/sim" --align se2
expect_error "eval: bad delta" "delta \"1km\"" "$firebot" eval "$work/est/est.tum" "$work/sim" --delta 1km
expect_error "eval: folder without ground truth" "no ground truth" "$firebot" eval "$work/est/est.tum" "$work/est"
# A map in the ground-truth frame (the trajectory is the ground truth itself): points 1..4 and 20 cm above the floor.
python3 - "$work/est/map.ply" <<'PY'
import struct, sys
pts = [(10, 4.5, z) for z in (0.01, 0.02, 0.03, 0.04, 0.2)]
with open(sys.argv[1], 'wb') as f:
    f.write(b'ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n'
            b'property float intensity\nproperty uint observations\nproperty uint map_id\nend_header\n')
    for p in pts: f.write(struct.pack('<4f2I', *p, 0.5, 2, 1))
PY
expect_ok "eval-map with the dataset's scene" "$firebot" eval-map "$work/est/map.ply" --trajectory "$work/sim/groundtruth.tum" --gt "$work/sim"
json_check "$work/est/eval_map.json" "d['schema']=='firebot.eval_map/1' and d['points']==5 and abs(d['distance_m']['median']-0.03)<1e-4 and abs(d['within_5cm']-0.8)<1e-9 and d['outside_room']==0" \
  && pass "eval_map.json: median 3 cm, 80 % within 5 cm" || fail "eval_map.json content: $(cat "$work/est/eval_map.json")"
echo "plx" >"$work/est/broken.ply"
expect_error "eval-map: malformed PLY names the file" "broken.ply: not a PLY" "$firebot" eval-map "$work/est/broken.ply" --trajectory "$work/sim/groundtruth.tum" --gt "$work/sim"
cp "$work/sim/groundtruth.tum" "$work/est/gt_alone.tum"
expect_error "eval-map: no scene asks for --scene" "give the simulator's scene with --scene" "$firebot" eval-map "$work/est/map.ply" --trajectory "$work/sim/groundtruth.tum" --gt "$work/est/gt_alone.tum"

# firebot slam: 20 frames of garage-hot (what scripts/run.sh FRAMES=20 puts in data/garage-hot-20,
# simulated here as data/ is not in git), the pipeline rows, what it refuses, a real SIGINT.
src=$(cd "$(dirname "$0")/.." && pwd)
expect_ok "slam --help" "$firebot" slam --help
grep -q -- "--deterministic" "$work/out" && pass "slam --help lists --deterministic" || fail "slam --help lists --deterministic"
expect_ok "simulate garage-hot, 20 pairs" "$firebot" simulate --preset garage-hot --frames 20 --out "$work/garage-hot-20" --quiet
expect_ok "slam on garage-hot-20, deterministic" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/slam20" --deterministic --quiet
for f in trajectory.tum trajectory_body.tum keyframes.tum map.ply map_filtered.ply slam.json timing.json eval.json; do
  [[ -s "$work/slam20/$f" ]] || fail "slam output $f missing"
done
json_check "$work/slam20/slam.json" "d['schema']=='firebot.slam-run/1' and d['completed'] and d['totals']['frames']==20 and d['totals']['tracked']+d['totals']['frozen']==20 and d['totals']['maps']==1 and d['mode']['deterministic'] and 'timing' not in d" \
  && pass "slam.json: 20 frames tracked, one map, no timings in deterministic mode" || fail "slam.json content: $(head -c 600 "$work/slam20/slam.json")"
[[ $(grep -vc '^#' "$work/slam20/trajectory.tum") -eq 20 ]] && pass "trajectory.tum has 20 poses" || fail "trajectory.tum poses"
json_check "$work/slam20/eval.json" "d['associated']==20 and d['ate']['rmse']<0.008" && pass "eval.json: 20 poses, ATE < 8 mm (measured 6.4 mm)" || fail "eval.json: $(head -c 400 "$work/slam20/eval.json")"
expect_ok "eval of the SLAM's body trajectory" "$firebot" eval "$work/slam20/trajectory_body.tum" "$work/garage-hot-20" --out "$work/slam20_body" --quiet
json_check "$work/slam20_body/eval.json" "d['frame']=='body' and d['groundtruth_interpolated'] and d['associated']==20 and d['ate']['rmse']<0.01" \
  && pass "trajectory_body.tum against the body ground truth: 20 poses, ATE < 1 cm" || fail "body eval: $(head -c 400 "$work/slam20_body/eval.json")"
expect_ok "slam with --pipeline-config thesis.json --pipeline ORB-BRIEF" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/slam_orb" --pipeline-config "$src/configs/thesis.json" --pipeline ORB-BRIEF --frames 10 --quiet
json_check "$work/slam_orb/slam.json" "d['completed'] and d['config']['pipeline']['name']=='ORB-BRIEF' and d['totals']['frames']==10" \
  && pass "slam.json records the ORB-BRIEF row" || fail "slam ORB-BRIEF slam.json"
expect_error "slam: the gradient pipeline is refused with the reason" "has no descriptor.*SLAM needs descriptors" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/slam_grad" --pipeline-config "$src/configs/thesis.json" --pipeline "Gradient-based (8-bit)"
[[ $(wc -l <"$work/err") -eq 1 ]] && grep -q "^error: " "$work/err" && pass "slam: the refusal is one error line" || fail "slam error format: $(cat "$work/err")"
expect_error "slam: --pipeline without --pipeline-config" "go together" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/x" --pipeline ORB-BRIEF
expect_ok "slam --imu (thermal-inertial) runs" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/slam_imu" --imu --deterministic --quiet
json_check "$work/slam_imu/slam.json" "d['completed'] and d['imu']['enabled'] and d['config']['imu']['enabled'] and d['imu']['samples']>50" \
  && pass "slam.json has the imu section" || fail "slam --imu slam.json: $(head -c 300 "$work/slam_imu/slam.json")"
cp -r "$work/garage-hot-20" "$work/no-imu-20" && rm -rf "$work/no-imu-20/mav0/imu0"
expect_error "slam --imu without an IMU names what is missing" "no-imu-20/mav0/imu0/sensor.yaml: thermal-inertial mode" "$firebot" slam --dataset "$work/no-imu-20" --out "$work/x" --imu
# A damaged IMU file: out of order, a duplicate, a NaN, a 0.3 s gap, a last line cut short.
cp -r "$work/garage-hot-20" "$work/bad-imu-20"
python3 - "$work/bad-imu-20/mav0/imu0/data.csv" <<'PY'
import sys
path = sys.argv[1]
lines = open(path).read().splitlines()
head, rows = [l for l in lines if l.startswith('#')], [l for l in lines if l and not l.startswith('#')]
rows[10], rows[11] = rows[11], rows[10]            # out of order
rows.insert(20, rows[20])                          # duplicated stamp
f = rows[30].split(','); f[4] = 'nan'; rows[30] = ','.join(f)
del rows[40:70]                                    # a 0.3 s gap at 100 Hz
rows.append(rows[-1].split(',')[0][:-3] + '999,0.1,0.2')  # cut short
open(path, 'w').write('\n'.join(head + rows) + '\n')
PY
expect_ok "slam (stereo) is not stopped by a damaged IMU file" "$firebot" slam --dataset "$work/bad-imu-20" --out "$work/slam_badimu_st" --frames 5 --deterministic --quiet
expect_ok "slam --imu on a damaged IMU file runs with warnings" "$firebot" slam --dataset "$work/bad-imu-20" --out "$work/slam_badimu" --imu --deterministic --quiet
for what in "last line is cut short" "earlier than the sample before" "stamp of an earlier sample" "NaN or infinite" "no IMU sample for 0.3"; do
  grep -qi "$what" "$work/err" && pass "slam --imu warns: $what" || fail "slam --imu warning '$what' missing: $(cat "$work/err")"
done
json_check "$work/slam_badimu/slam.json" "d['completed'] and len(d['imu']['warnings'])>=4" && pass "slam.json lists the IMU warnings" || fail "imu warnings in slam.json"
expect_error "slam: missing dataset folder names it" "error: .*/no_such_seq: sequence folder not found" "$firebot" slam --dataset "$work/no_such_seq" --out "$work/x"
expect_error "slam: a missing vocabulary names the file" "no_such.voc: no such file" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/x" --vocabulary "$work/no_such.voc"
expect_error "slam: a malformed --blackout says what is expected" "expected START:DURATION" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/x" --blackout 5
printf 'FBMAP garbage' >"$work/bad.fbmap"
expect_error "slam: a corrupt map file names the file" "bad.fbmap" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/x" --load-map "$work/bad.fbmap"
expect_ok "slam --save-map" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/slam_save" --frames 10 --deterministic --save-map "$work/g.fbmap" --quiet
expect_ok "slam --load-map of that map" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/slam_load" --first 5 --frames 10 --deterministic --load-map "$work/g.fbmap" --quiet
json_check "$work/slam_load/slam.json" "d['completed'] and d['totals']['maps']==1 and d['frames'][0]['state']=='relocalised'" \
  && pass "slam --load-map relocalises in the saved map" || fail "slam --load-map: $(head -c 600 "$work/slam_load/slam.json")"
echo '{"tracking": {"min_inlier": 20}}' >"$work/slam_typo.json"
expect_error "slam: config typo names the file and key" "slam_typo.json.*min_inlier" "$firebot" slam --dataset "$work/garage-hot-20" --out "$work/x" --config "$work/slam_typo.json"
[[ $(rc_of "$firebot" slam --dataset "$work/no_such_seq" --out "$work/x") -eq 1 ]] && pass "slam: a bad input exits 1" || fail "slam: bad input exit code"

# firebot vocab / loops: a small vocabulary on the tiny simulated sequence, then what a user can get wrong.
expect_ok "vocab --help" "$firebot" vocab --help
expect_ok "loops --help" "$firebot" loops --help
expect_ok "vocab train on the tiny preset, k 4, L 2" "$firebot" vocab train --dataset "$work/sim" --out "$work/tiny.voc" --k 4 --levels 2 --stride 2 --quiet
json_check "$work/tiny.voc.json" "d['schema']=='firebot.vocab-train/1' and d['images']==6 and 1<d['words']<=16 and d['vocabulary']['descriptor_type']=='brief' and d['vocabulary']['pipeline_name']=='SURF-BRIEF' and d['peak_rss_bytes']>0 and d['training_seconds']>=0 and d['descriptors']>100" \
  && pass "vocab: training record beside the vocabulary" || fail "vocab training record: $(head -c 600 "$work/tiny.voc.json")"
expect_ok "vocab info" "$firebot" vocab info "$work/tiny.voc"
grep -q "descriptor_type: brief" "$work/out" && grep -q "branching: 4" "$work/out" && pass "vocab info prints the header" || fail "vocab info: $(cat "$work/out")"
expect_ok "loops on the tiny sequence" "$firebot" loops --dataset "$work/sim" --vocab "$work/tiny.voc" --every 1 --min-gap 0.2 --out "$work/loops" --quiet
json_check "$work/loops/loops.json" "d['schema']=='firebot.loops/1' and d['images']==12 and d['ground_truth'] and len(d['queries'])>0 and len(d['precision_recall'])==40 and d['vocabulary']['branching']==4" \
  && [[ -s "$work/loops/similarity.png" && -s "$work/loops/loops.md" ]] && pass "loops: loops.json, loops.md and similarity.png" || fail "loops outputs: $(head -c 600 "$work/loops/loops.json")"
expect_ok "vocab train ORB" "$firebot" vocab train --dataset "$work/sim" --out "$work/orb.voc" --k 4 --levels 2 --stride 4 --pipeline-config "$src/configs/thesis.json" --pipeline ORB --quiet
expect_error "loops: a vocabulary of another descriptor names both" "orb.voc: the vocabulary was trained for descriptor 'orb'.*gives 'brief'" "$firebot" loops --dataset "$work/sim" --vocab "$work/orb.voc" --out "$work/loops_bad"
[[ $(wc -l <"$work/err") -eq 1 ]] && pass "loops: the refusal is one error line" || fail "loops error format: $(cat "$work/err")"
expect_error "loops: missing vocabulary names the file" "error: .*no_such.voc: no such file" "$firebot" loops --dataset "$work/sim" --vocab "$work/no_such.voc" --out "$work/loops_bad"
expect_error "vocab info: missing vocabulary names the file" "no_such.voc: no such file" "$firebot" vocab info "$work/no_such.voc"
expect_error "vocab info: a foreign file is refused" "tiny.voc.json: not a firebot vocabulary" "$firebot" vocab info "$work/tiny.voc.json"
expect_error "vocab train: the gradient pipeline has no descriptor" "Gradient-based (8-bit)\" has no descriptor" "$firebot" vocab train --dataset "$work/sim" --out "$work/grad.voc" --pipeline-config "$src/configs/thesis.json" --pipeline "Gradient-based (8-bit)"
expect_error "vocab train: missing dataset names it" "error: .*/no_such_seq: sequence folder not found" "$firebot" vocab train --dataset "$work/no_such_seq" --out "$work/x.voc"
expect_error "vocab train: too little data for k" "fewer than the 1000 branches" "$firebot" vocab train --dataset "$work/sim" --out "$work/x.voc" --k 1000 --stride 12 --quiet
expect_error "loops: missing dataset names it" "error: .*/no_such_seq: sequence folder not found" "$firebot" loops --dataset "$work/no_such_seq" --vocab "$work/tiny.voc" --out "$work/loops_bad"
[[ ! -e "$work/x.voc" && ! -e "$work/grad.voc" ]] && pass "vocab train: no file after an error" || fail "vocab train left a file after an error"

# SIGINT in the middle of a run: exit 130, outputs written with "completed": false.
# --realtime plays the 150 frames at 20 fps (7.5 s), so 1 s after the handler is
# installed (SigCgt in /proc) the run is certainly in the middle.
echo '{"width": 320, "height": 256, "fx": 204, "fy": 205, "cx_left": 163, "cy_left": 129, "cx_right": 157.5, "cy_right": 126.5}' >"$work/half.json"
expect_ok "simulate garage-hot, 150 pairs at 320 x 256" "$firebot" simulate --preset garage-hot --frames 150 --config "$work/half.json" --out "$work/sim150" --quiet
"$firebot" slam --dataset "$work/sim150" --out "$work/slam_int" --realtime --quiet >"$work/int_out" 2>"$work/int_err" &
slam_pid=$!
for _ in $(seq 200); do
  mask=$(awk '/^SigCgt:/ {print $2}' "/proc/$slam_pid/status" 2>/dev/null)
  [[ -n "$mask" ]] && (( (16#$mask & 2) != 0 )) && break
  sleep 0.05
done
sleep 1
kill -INT "$slam_pid" 2>/dev/null
wait "$slam_pid"
slam_rc=$?
[[ $slam_rc -eq 130 ]] && pass "slam: SIGINT exits 130" || fail "slam: SIGINT exit $slam_rc: $(cat "$work/int_err")"
grep -q "stopped by signal 2" "$work/int_err" && pass "slam: SIGINT says so on stderr" || fail "slam: SIGINT stderr: $(cat "$work/int_err")"
json_check "$work/slam_int/slam.json" "d['completed']==False and d['interrupted_by_signal']==2 and 0<d['totals']['frames']<150 and d['error'] is None" \
  && pass "slam: partial slam.json after SIGINT" || fail "slam: slam.json after SIGINT: $(head -c 400 "$work/slam_int/slam.json" 2>/dev/null)"
[[ $(grep -vc '^#' "$work/slam_int/trajectory.tum") -gt 0 ]] && head -c 4 "$work/slam_int/map.ply" | grep -q ply \
  && pass "slam: trajectory and map written after SIGINT" || fail "slam: outputs after SIGINT"
ls "$work/slam_int" | grep -q '\.tmp-' && fail "slam: temporaries left after SIGINT" || pass "slam: no temporaries left after SIGINT"
# SIGTERM: 128 + 15.
"$firebot" slam --dataset "$work/sim150" --out "$work/slam_term" --realtime --quiet >"$work/int_out" 2>"$work/int_err" &
slam_pid=$!
for _ in $(seq 200); do
  mask=$(awk '/^SigCgt:/ {print $2}' "/proc/$slam_pid/status" 2>/dev/null)
  [[ -n "$mask" ]] && (( (16#$mask & 16384) != 0 )) && break
  sleep 0.05
done
sleep 1
kill -TERM "$slam_pid" 2>/dev/null
wait "$slam_pid"
slam_rc=$?
[[ $slam_rc -eq 143 ]] && pass "slam: SIGTERM exits 143" || fail "slam: SIGTERM exit $slam_rc: $(cat "$work/int_err")"


echo "$passes passed, $failures failed"
[[ $failures -eq 0 ]]
