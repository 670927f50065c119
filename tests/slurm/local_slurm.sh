#!/usr/bin/env bash
# A throw-away single-node Slurm cluster on localhost (Debian 12: slurm-wlm
# 22.05 + munge), with every config, key, socket, state, spool, log and pid
# file inside one folder, so tests can submit real sbatch jobs (arrays,
# --dependency=afterok:) and several clusters can coexist with a system one.
#   local_slurm.sh install     install slurm-wlm and munge if missing (apt)
#   local_slurm.sh start DIR   start munged, slurmctld, slurmd under DIR (absolute);
#                              prints only `export SLURM_CONF=DIR/slurm.conf`
#   local_slurm.sh stop DIR    stop what `start DIR` started; never fails
# Diagnostics go to stderr. Root is what CI uses; as another user the daemons
# run as that user (jobs can then only run as that user too).
set -euo pipefail

PACKAGES=(slurm-wlm munge)

log() { echo "local_slurm: $*" >&2; }
die() { log "error: $*"; exit 1; }

# shellcheck source=../apt_install.sh
source "$(dirname "$0")/../apt_install.sh"
do_install() { APT_INSTALL_TAG=local_slurm apt_install_quietly "${PACKAGES[@]}"; }

# Is TCP port $1 free on localhost? (Nothing accepts a connection there.)
port_free() { ! timeout 1 bash -c "exec 3<>/dev/tcp/127.0.0.1/$1" 2>/dev/null; }

# Two consecutive free ports (slurmctld, slurmd) from 17000-19999, starting
# at a random place so that concurrent clusters rarely try the same pair.
pick_ports() {
  local p=$((17000 + (RANDOM % 1500) * 2)) i
  for ((i = 0; i < 200; i++)); do
    if port_free "$p" && port_free "$((p + 1))"; then
      echo "$p"
      return 0
    fi
    p=$((p + 2))
    ((p < 20000)) || p=17000
  done
  return 1
}

# Is process $1 running? /proc/PID/stat is "PID (COMM) STATE ...": a zombie
# (Z) has exited; here PID 1 may take seconds to reap orphaned daemons.
running() {
  local stat
  stat=$(cat "/proc/$1/stat" 2>/dev/null) || return 1
  stat=${stat##*) }
  [[ ${stat%% *} != Z ]]
}

# pid from pid file $1 if that process is running and its command is $2.
live_pid() {
  local pid
  pid=$(cat "$1" 2>/dev/null) || return 1
  [[ $pid =~ ^[0-9]+$ ]] && [[ $(cat "/proc/$pid/comm" 2>/dev/null) == "$2" ]] && running "$pid" && echo "$pid"
}

# Did the daemon of pid file $1 (command $2) exit? Not while the pid file is
# still missing: a daemon writes it a moment after its parent returns.
exited() { [[ -e $1 ]] && ! live_pid "$1" "$2" >/dev/null; }

# Stop the daemons named by "PIDFILE:COMMAND" arguments: SIGTERM to all at
# once, wait up to 15 s for them to exit, then SIGKILL.
stop_daemons() {
  local spec pid pids=() i alive
  for spec in "$@"; do
    pid=$(live_pid "${spec%%:*}" "${spec##*:}") && kill -TERM "$pid" 2>/dev/null && pids+=("$pid")
  done
  for ((i = 0; i < 150; i++)); do
    alive=0
    for pid in "${pids[@]}"; do running "$pid" && alive=1; done
    ((alive)) || return 0
    sleep 0.1
  done
  log "pids ${pids[*]} ignored SIGTERM for 15 s, killing them"
  kill -KILL "${pids[@]}" 2>/dev/null || true
}

do_stop() {
  local dir=$1
  [[ -f $dir/slurm.conf ]] || return 0
  export SLURM_CONF=$dir/slurm.conf
  # Cancel what is still queued or running, so no slurmstepd or job process
  # outlives its cluster (they are not children of slurmd).
  if live_pid "$dir/run/slurmctld.pid" slurmctld >/dev/null; then
    local jobs
    jobs=$(timeout 10 squeue -h -o %A 2>/dev/null | sort -u | tr '\n' ' ') || true
    if [[ -n ${jobs// /} ]]; then
      # shellcheck disable=SC2086  # a list of job ids
      timeout 10 scancel $jobs 2>/dev/null || true
      local i
      for ((i = 0; i < 50; i++)); do
        [[ -z $(timeout 5 squeue -h -o %A 2>/dev/null) ]] && break
        sleep 0.2
      done
    fi
  fi
  stop_daemons "$dir/run/slurmd.pid:slurmd" "$dir/run/slurmctld.pid:slurmctld" "$dir/munge/munged.pid:munged"
}

do_start() {
  local dir=$1
  [[ $dir == /* ]] || die "DIR must be an absolute path, got '$dir'"
  local cmd
  for cmd in munged mungekey slurmctld slurmd sinfo scontrol; do
    command -v "$cmd" >/dev/null || die "'$cmd' not found: run '$0 install' first"
  done
  if live_pid "$dir/run/slurmctld.pid" slurmctld >/dev/null || live_pid "$dir/munge/munged.pid" munged >/dev/null; then
    die "a cluster is already running in $dir ('$0 stop $dir' first)"
  fi
  local user
  user=$(id -un)
  mkdir -p "$dir"/{log,run,state,spool,munge}
  # munged refuses a key, pid or seed folder that group or others may write,
  # and a socket that not every user can reach: each folder on the socket's
  # path, up to /, must be executable by all (a mktemp -d folder is 0700).
  # So DIR gets go+x (still unreadable to others) and DIR/munge is 0711; the
  # key is 0400. Folders above DIR are the caller's: --force (below) lets
  # munged run under a 0700 or group-writable one too (the socket is only
  # this cluster's, so nothing is exposed).
  chmod go+x "$dir"
  chmod 0711 "$dir/munge"
  # A fresh cluster each time: state from an earlier run (jobs, node states)
  # would otherwise be recovered by slurmctld.
  rm -rf "${dir:?}"/state/* "${dir:?}"/spool/* "$dir"/run/*.pid "$dir/munge/munged.pid"
  mkdir -p "$dir/spool/slurmd"

  # ---- munge ----------------------------------------------------------------
  local sock=$dir/munge/munge.socket.2
  rm -f "$dir/munge/munge.key" "$sock" "$sock.lock"
  mungekey --create --keyfile="$dir/munge/munge.key" >&2
  chmod 0400 "$dir/munge/munge.key"
  munged --force --socket="$sock" --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" \
    --seed-file="$dir/munge/munged.seed" </dev/null >>"$dir/log/munged.log" 2>&1 ||
    die "munged did not start; read $dir/log/munged.log"
  local i
  for ((i = 0; i < 50; i++)); do [[ -S $sock ]] && break; sleep 0.1; done
  munge --socket="$sock" -n </dev/null | unmunge --socket="$sock" >/dev/null 2>&1 ||
    { do_stop "$dir"; die "munged does not answer on $sock; read $dir/log/munged.log"; }

  # ---- slurm.conf -----------------------------------------------------------
  # Real CPU topology and memory of this machine, e.g.
  # "NodeName=vm CPUs=2 Boards=1 SocketsPerBoard=1 CoresPerSocket=2 ThreadsPerCore=1 RealMemory=7950"
  local hw
  hw=$(slurmd -C 2>/dev/null | head -1 | sed -E 's/^NodeName=[^ ]+ *//; s/ *UpTime=.*//')
  [[ $hw == *CPUs=* && $hw == *RealMemory=* ]] || { do_stop "$dir"; die "cannot read the node's hardware from 'slurmd -C'"; }
  local port
  port=$(pick_ports) || { do_stop "$dir"; die "no two free consecutive ports in 17000-19999"; }
  # The node is called "localhost" whatever the hostname (container hostnames
  # often do not resolve); slurmd is started with -N localhost to match.
  # SlurmctldHost=localhost is accepted by slurmctld as "this host".
  cat >"$dir/slurm.conf" <<EOF
# Generated by tests/slurm/local_slurm.sh for a throw-away test cluster.
ClusterName=localtest
SlurmctldHost=localhost
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool/slurmd
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# No cgroups, no accounting: nothing outside DIR is needed.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
MailProg=/bin/true
# Per CPU scheduling: each 1-CPU task of an array runs alongside the others.
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
# Schedule batch jobs at once (default: up to 3 s later), for quick tests.
SchedulerParameters=batch_sched_delay=0
ReturnToService=2
# Finished jobs stay visible to scontrol for 5 minutes.
MinJobAge=300
KillWait=5
InactiveLimit=0
NodeName=localhost NodeAddr=127.0.0.1 $hw State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF=$dir/slurm.conf

  # ---- daemons ----------------------------------------------------------------
  # stdio is detached so that a caller's $(...) does not wait for the
  # daemons; -i: slurmctld starts despite the missing state files.
  slurmctld -i </dev/null >>"$dir/log/slurmctld.log" 2>&1 ||
    { do_stop "$dir"; die "slurmctld did not start; read $dir/log/slurmctld.log"; }
  slurmd -N localhost </dev/null >>"$dir/log/slurmd.log" 2>&1 ||
    { do_stop "$dir"; die "slurmd did not start; read $dir/log/slurmd.log"; }

  local state="" deadline=$((SECONDS + 30))
  while ((SECONDS < deadline)); do
    if exited "$dir/run/slurmctld.pid" slurmctld; then do_stop "$dir"; die "slurmctld exited; read $dir/log/slurmctld.log"; fi
    if exited "$dir/run/slurmd.pid" slurmd; then do_stop "$dir"; die "slurmd exited; read $dir/log/slurmd.log"; fi
    state=$(timeout 5 sinfo -h -N -n localhost -o %T 2>/dev/null | head -1) || state=""
    if [[ $state == idle ]]; then
      echo "export SLURM_CONF=$dir/slurm.conf"
      return 0
    fi
    # "unknown" until slurmd registers; a node that registered but is down
    # or drained (e.g. after a failed earlier run) is put back in service.
    if [[ $state == down* || $state == drain* ]]; then
      timeout 5 scontrol update nodename=localhost state=resume >&2 || true
    fi
    sleep 0.5
  done
  do_stop "$dir"
  die "node not idle after 30 s (state '${state:-none}'); read $dir/log/slurmctld.log and $dir/log/slurmd.log"
}

case "${1:-}" in
  install) do_install ;;
  start) [[ $# -eq 2 ]] || die "usage: $0 start DIR"; do_start "$2" ;;
  stop) [[ $# -eq 2 ]] || die "usage: $0 stop DIR"; do_stop "$2" || true ;;
  *) die "usage: $0 install | start DIR | stop DIR" ;;
esac
