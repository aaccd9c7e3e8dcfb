#!/usr/bin/env bash
# A single-node Slurm cluster in a temporary folder, for tests: sourced, it defines
#   slurm_start DIR   starts munged, slurmctld and slurmd (as root) with their keys, sockets, state, logs and a
#                     generated slurm.conf under DIR, exports SLURM_CONF, and waits until the node is idle;
#   slurm_stop        stops the daemons slurm_start started (and only those);
#   slurm_logs        prints the daemons' logs (for a failed test).
# Nothing outside DIR is read or written: the system's /etc/slurm and /etc/munge stay untouched, and the ports are
# free ones, so a cluster that already runs on the machine is not disturbed.
# Needs the Debian packages slurm-wlm and munge (scripts/setup installs them).

slurm_pids=()
slurm_dir=""

slurm_free_port() {  # prints a TCP port nothing listens on
  local port
  while :; do
    port=$((20000 + RANDOM % 20000))
    if ! (exec 3<> "/dev/tcp/127.0.0.1/$port") 2> /dev/null; then echo "$port"; return; fi
  done
}

slurm_logs() {
  local f
  for f in "$slurm_dir"/munged.log "$slurm_dir"/slurmctld.log "$slurm_dir"/slurmd.log; do
    [ -f "$f" ] && { echo "== $f"; tail -n 40 "$f"; }
  done
}

slurm_stop() {
  local pid
  for pid in "${slurm_pids[@]}"; do kill "$pid" 2> /dev/null || true; done
  for pid in "${slurm_pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2> /dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2> /dev/null || true
  done
  slurm_pids=()
}

slurm_start() {
  slurm_dir="$1"
  local tool
  for tool in munged mungekey slurmctld slurmd sbatch sinfo; do
    command -v "$tool" > /dev/null || { echo "single_node_slurm: $tool not found (install slurm-wlm and munge)" >&2; return 1; }
  done
  if [ "$(id -u)" != 0 ]; then echo "single_node_slurm: the daemons run as root; run the test as root" >&2; return 1; fi
  mkdir -p "$slurm_dir"/munge "$slurm_dir"/state "$slurm_dir"/spool
  chmod 700 "$slurm_dir" "$slurm_dir"/munge
  mungekey --create --keyfile="$slurm_dir/munge/munge.key" --force > /dev/null
  munged --force --socket="$slurm_dir/munge/munge.socket" --key-file="$slurm_dir/munge/munge.key" \
    --pid-file="$slurm_dir/munge/munged.pid" --seed-file="$slurm_dir/munge/munged.seed" \
    --log-file="$slurm_dir/munged.log" --foreground > "$slurm_dir/munged.out" 2>&1 &
  slurm_pids+=($!)
  for _ in $(seq 100); do [ -S "$slurm_dir/munge/munge.socket" ] && break; sleep 0.1; done
  [ -S "$slurm_dir/munge/munge.socket" ] || { echo "single_node_slurm: munged did not start" >&2; slurm_logs >&2; return 1; }

  local host node
  host="$(hostname -s)"
  node="$(slurmd -C | head -n 1)"  # NodeName=<host> CPUs=... RealMemory=...: this machine as slurmd sees it
  cat > "$slurm_dir/slurm.conf" <<CONF
ClusterName=nodtamp-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$(slurm_free_port)
SlurmdPort=$(slurm_free_port)
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$slurm_dir/munge/munge.socket
StateSaveLocation=$slurm_dir/state
SlurmdSpoolDir=$slurm_dir/spool
SlurmctldPidFile=$slurm_dir/slurmctld.pid
SlurmdPidFile=$slurm_dir/slurmd.pid
SlurmctldLogFile=$slurm_dir/slurmctld.log
SlurmdLogFile=$slurm_dir/slurmd.log
# No cgroups: the test machine may be a container without a writable cgroup tree.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
# The loopback address: the machine's host name need not resolve.
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF="$slurm_dir/slurm.conf"
  slurmctld -D -i -f "$SLURM_CONF" > "$slurm_dir/slurmctld.out" 2>&1 &
  slurm_pids+=($!)
  slurmd -D -f "$SLURM_CONF" > "$slurm_dir/slurmd.out" 2>&1 &
  slurm_pids+=($!)
  local state=""
  for _ in $(seq 300); do
    state="$(sinfo -h -n "$host" -o %T 2> /dev/null || true)"
    [ "$state" = idle ] && return 0
    sleep 0.2
  done
  echo "single_node_slurm: node $host is '${state:-unknown}', not idle, after 60 s" >&2
  slurm_logs >&2
  return 1
}
