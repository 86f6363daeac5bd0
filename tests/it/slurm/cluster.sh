#!/usr/bin/env bash
# A throwaway single-node Slurm cluster on this machine, for the scheduler interop test.
#
#   cluster.sh install        install Slurm and MUNGE from Debian's packages if missing
#   cluster.sh start DIR      write DIR/slurm.conf, start munged, slurmctld and slurmd
#                             (everything they write stays in DIR; loopback only) and wait
#                             until the node takes jobs; prints the SLURM_CONF to export
#   cluster.sh stop DIR       stop the daemons started in DIR (by their pid files)
#
# Nothing of the machine's own Slurm or MUNGE setup is used or changed: the key, socket,
# state, spool, logs and pid files are all under DIR, and the ports are picked free.
set -euo pipefail

die() { echo "cluster.sh: $*" >&2; exit 1; }

install() {
  if command -v slurmctld >/dev/null && command -v slurmd >/dev/null \
     && command -v sbatch >/dev/null && command -v munged >/dev/null; then
    return 0
  fi
  [ "$(id -u)" -eq 0 ] || die "Slurm is not installed and installing it needs root"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq || die "apt-get update failed"
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null \
    || die "apt-get install slurm-wlm munge failed"
}

free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'
}

start() {
  local dir=$1
  mkdir -p "$dir"/{state,spool,munge}
  dir=$(cd "$dir" && pwd)
  local host; host=$(hostname -s)
  local cpus; cpus=$(nproc)
  local mem; mem=$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
  local ctld_port; ctld_port=$(free_port)
  local slurmd_port; slurmd_port=$(free_port)

  # MUNGE with its own key and socket.
  local key=$dir/munge/munge.key sock=$dir/munge/munge.socket
  dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
  chmod 0400 "$key"
  chmod 0700 "$dir/munge"
  munged --force --key-file="$key" --socket="$sock" --pid-file="$dir/munge/munged.pid" \
    --log-file="$dir/munge/munged.log" --seed-file="$dir/munge/munged.seed" \
    || die "munged did not start (see $dir/munge/munged.log)"

  cat > "$dir/slurm.conf" <<CONF
ClusterName=chutesim-ci
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$sock
CredType=cred/munge
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=5
Waittime=0
NodeName=$host NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF
  # (No cgroup.conf: with proctrack/pgid and task/none slurmd does not use cgroups.)
  :

  export SLURM_CONF=$dir/slurm.conf
  slurmctld -i -f "$dir/slurm.conf" || die "slurmctld did not start (see $dir/slurmctld.log)"
  slurmd -f "$dir/slurm.conf" || die "slurmd did not start (see $dir/slurmd.log)"

  # Wait (bounded) until the node is idle.
  local i state=""
  for i in $(seq 1 120); do
    state=$(sinfo -h -N -o '%T' 2>/dev/null | head -n 1 || true)
    case "$state" in
      idle*|mixed*|allocated*) echo "$dir/slurm.conf"; return 0 ;;
    esac
    sleep 0.5
  done
  echo "--- slurmctld.log" >&2; tail -n 30 "$dir/slurmctld.log" >&2 || true
  echo "--- slurmd.log" >&2; tail -n 30 "$dir/slurmd.log" >&2 || true
  die "the node did not become idle within 60 s (state: '${state:-none}')"
}

stop() {
  local dir=$1 f
  for f in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    if [ -s "$f" ]; then
      kill "$(cat "$f")" 2>/dev/null || true
    fi
  done
  # Give them a moment, then make sure.
  sleep 1
  for f in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    if [ -s "$f" ]; then
      kill -9 "$(cat "$f")" 2>/dev/null || true
    fi
  done
}

case "${1:-}" in
  install) install ;;
  start) [ $# -eq 2 ] || die "usage: cluster.sh start DIR"; start "$2" ;;
  stop) [ $# -eq 2 ] || die "usage: cluster.sh stop DIR"; stop "$2" ;;
  *) die "usage: cluster.sh install | start DIR | stop DIR" ;;
esac
