#!/usr/bin/env bash
# Self-check of local_slurm.sh: a throw-away cluster runs a 2-task job array
# and a job that depends on it (--dependency=afterok:), then is stopped.
# Installs nothing: without Slurm and munge it skips (exit 77, as automake
# and ctest's SKIP_RETURN_CODE expect). Prints PASS on success.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)

for cmd in sbatch scontrol sinfo slurmctld slurmd munged mungekey; do
  if ! command -v "$cmd" >/dev/null; then
    echo "SKIP: '$cmd' not found (bash $here/local_slurm.sh install provides it)"
    exit 77
  fi
done

dir=$(mktemp -d)
# Stop the daemons even when a check fails, before removing their folder.
trap 'bash "$here/local_slurm.sh" stop "$dir"; rm -rf "$dir"' EXIT
fail() {
  echo "FAIL: $*"
  tail -n 20 "$dir"/log/*.log "$dir"/job/*.out 2>/dev/null || true
  exit 1
}

eval "$(bash "$here/local_slurm.sh" start "$dir")"
[[ $SLURM_CONF == "$dir/slurm.conf" ]] || fail "start printed SLURM_CONF=$SLURM_CONF"

mkdir "$dir/job"
# Each task marks its start and waits (up to 30 s) for the other's mark, so
# the outputs only appear if both 1-CPU tasks ran at once (CR_CPU).
cat >"$dir/job/task.sh" <<'TASK'
#!/bin/bash
touch "started_$SLURM_ARRAY_TASK_ID"
for ((i = 0; i < 60; i++)); do
  if [[ -e started_0 && -e started_1 ]]; then
    echo "$SLURM_ARRAY_TASK_ID" >"out_$SLURM_ARRAY_TASK_ID"
    exit 0
  fi
  sleep 0.5
done
echo "the other task did not start within 30 s" >&2
exit 1
TASK
array=$(sbatch --parsable --array=0-1 --chdir="$dir/job" --output="$dir/job/array_%a.out" "$dir/job/task.sh")
array=${array%%;*} # --parsable prints "jobid[;cluster]"
# The dependent job reads both outputs: it only sees them if it ran after them.
sbatch --parsable --dependency=afterok:"$array" --chdir="$dir/job" --output="$dir/job/after.out" \
  --wrap 'cat out_0 out_1 > after' >/dev/null

# Poll for the last file (no accounting, so no sacct); 120 s is generous.
for ((i = 0; i < 240; i++)); do
  [[ -s $dir/job/after ]] && break
  sleep 0.5
done
[[ -s $dir/job/after ]] ||
  fail "the dependent job wrote nothing within 120 s; $(scontrol show job "$array" | grep -o 'JobState=[A-Z]*' | tr '\n' ' ')"
[[ $(cat "$dir/job/out_0") == 0 && $(cat "$dir/job/out_1") == 1 ]] || fail "array outputs: $(cat "$dir"/job/out_* 2>&1)"
[[ $(cat "$dir/job/after") == $'0\n1' ]] || fail "dependent job output: $(cat "$dir/job/after")"
echo PASS
