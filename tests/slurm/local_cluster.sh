#!/usr/bin/env bash
# A one-node Slurm cluster on localhost, everything in one folder:
#   local_cluster.sh start DIR [OWNER_PID]
#                                munge key, munged, slurm.conf, slurmctld and slurmd, all in DIR;
#                                returns once sinfo shows the node idle. With OWNER_PID the cluster
#                                also stops by itself once that process has ended (a test killed
#                                for its time leaves nothing running).
#   local_cluster.sh stop DIR    cancels its jobs and ends every process start began (by its pid files)
# Clients talk to it with SLURM_CONF=DIR/slurm.conf (start prints that line).
# Exit codes: 0 done; 77 the cluster cannot start here (a program missing, not permitted, no free
# port, a daemon that stopped), with the reason and the logs' last lines on stderr; 2 misuse.
# Uses Debian 12's slurm-wlm and munge; needs neither systemd nor the system's /run/munge.
set -uo pipefail

# The daemons are in /usr/sbin, which a normal user's PATH often lacks.
export PATH="$PATH:/usr/sbin:/sbin"

readonly cannot_run=77
readonly up_within_s=10     # the cluster comes up in about a second
readonly down_within_s=10

usage() { echo "usage: local_cluster.sh start DIR [OWNER_PID] | stop DIR" >&2; exit 2; }
[ $# -ge 2 ] || usage
action=$1
dir=$2
owner=${3:-}
case "$action:$#:$owner" in
  start:2:|stop:2:) ;;
  start:3:*[!0-9]*) usage ;;
  start:3:*) ;;
  *) usage ;;
esac

show_logs() {
  local log
  for log in "$dir"/munged.log "$dir"/slurmctld.log "$dir"/slurmd.log "$dir"/*.out; do
    [ -s "$log" ] || continue
    echo "--- last lines of $log" >&2
    tail -n 15 "$log" >&2
  done
}

# Says why, shows the logs, stops what was started, and exits with 77.
cannot_start() {
  echo "local_cluster: the cluster cannot start here: $*" >&2
  show_logs
  bash "$0" stop "$dir" >/dev/null 2>&1
  exit "$cannot_run"
}

# Ports in use (listening or bound, TCP over IPv4 and IPv6), from /proc so no tool is needed.
ports_in_use() {
  local file
  for file in /proc/net/tcp /proc/net/tcp6; do
    [ -r "$file" ] || continue
    while read -r _ local_address _; do
      [ "$local_address" = local_address ] && continue
      echo $((16#${local_address##*:}))
    done <"$file"
  done
}

# Two distinct free ports below the kernel's ephemeral range, drawn at random, so that two
# clusters, or a real one on its default 6817/6818, do not meet.
free_ports() {
  local used ephemeral_low port chosen=()
  used=" $(ports_in_use | tr '\n' ' ') "
  ephemeral_low=$(cut -f1 /proc/sys/net/ipv4/ip_local_port_range 2>/dev/null || echo 32768)
  for _ in $(seq 200); do
    port=$((20000 + RANDOM % (ephemeral_low - 20000)))
    case "$used ${chosen[*]} " in *" $port "*) continue ;; esac
    chosen+=("$port")
    [ ${#chosen[@]} -eq 2 ] && { echo "${chosen[@]}"; return 0; }
  done
  return 1
}

# Runs a daemon in the foreground of its own session, in the background of this script, and
# writes its pid to DIR/NAME.pid (its own pid files are not trusted: a daemon that forks is not
# the process started here).
launch() {
  local name=$1
  shift
  setsid "$@" >"$dir/$name.out" 2>&1 </dev/null &
  echo $! >"$dir/$name.pid"
}

alive() { [ -f "$dir/$1.pid" ] && kill -0 "$(cat "$dir/$1.pid")" 2>/dev/null; }

start() {
  local program
  for program in munged mungekey slurmctld slurmd sinfo sbatch scancel squeue setsid timeout; do
    command -v "$program" >/dev/null 2>&1 ||
      cannot_start "$program is not installed (Debian: apt-get install slurm-wlm munge)"
  done
  mkdir -p "$dir" || cannot_start "cannot make $dir"
  dir=$(cd "$dir" && pwd)
  [ -e "$dir/slurm.conf" ] && { echo "local_cluster: $dir already holds a cluster; stop it first" >&2; exit 2; }
  # A Unix socket's path holds at most 107 bytes.
  [ ${#dir} -le 90 ] || cannot_start "$dir is too long a path for munged's socket (90 characters at most)"
  # munged refuses folders others may write to.
  chmod 700 "$dir"
  mkdir -p "$dir/state" "$dir/spool" || cannot_start "cannot write to $dir"

  timeout 10 mungekey --create --keyfile="$dir/munge.key" >"$dir/mungekey.out" 2>&1 ||
    cannot_start "mungekey could not make a key: $(cat "$dir/mungekey.out")"
  chmod 600 "$dir/munge.key"
  launch munged munged --foreground --force --socket="$dir/munge.socket" --key-file="$dir/munge.key" \
    --log-file="$dir/munged.log" --pid-file="$dir/munged.pid.own" --seed-file="$dir/munged.seed"
  for _ in $(seq 50); do
    [ -S "$dir/munge.socket" ] && break
    alive munged || break
    sleep 0.1
  done
  [ -S "$dir/munge.socket" ] || cannot_start "munged did not start"

  local hardware cpus memory ports
  hardware=$(timeout 10 slurmd -C 2>/dev/null | head -n 1)
  cpus=$(sed -n 's/.*\bCPUs=\([0-9]*\).*/\1/p' <<<"$hardware")
  memory=$(sed -n 's/.*\bRealMemory=\([0-9]*\).*/\1/p' <<<"$hardware")
  { [ -n "$cpus" ] && [ -n "$memory" ]; } || cannot_start "slurmd -C did not report CPUs and RealMemory: '$hardware'"
  # The topology as slurmd -C reports it (Boards, sockets, cores, threads), under the name localhost.
  local topology
  topology=$(grep -o '\b\(Boards\|SocketsPerBoard\|CoresPerSocket\|ThreadsPerCore\)=[0-9]*' <<<"$hardware" | tr '\n' ' ')
  ports=$(free_ports) || cannot_start "no free TCP ports for slurmctld and slurmd"
  read -r controller_port node_port <<<"$ports"

  # A name of this cluster alone: Slurm sets SLURM_CLUSTER_NAME to it in every job, and the
  # daemons are started with it, which is how stop finds what is left of them.
  local cluster
  cluster=bcgtest$(od -An -N4 -tx4 /dev/urandom | tr -d ' ')
  echo "$cluster" >"$dir/cluster_name"
  cat >"$dir/slurm.conf" <<EOF
# A one-node test cluster, written by local_cluster.sh; everything it keeps is in $dir.
ClusterName=$cluster
SlurmctldHost=localhost
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
SlurmctldPort=$controller_port
SlurmdPort=$node_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid.own
SlurmdPidFile=$dir/slurmd.pid.own
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# No cgroups, no accounting, no mail: nothing outside DIR is needed.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
MailProg=/bin/true
PlugStackConfig=/dev/null
# Cores, not memory, are what the jobs share, so tasks of one CPU each run side by side.
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdTimeout=30
InactiveLimit=0
KillWait=2
MinJobAge=300
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus ${topology}RealMemory=$memory State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

  export SLURM_CONF="$dir/slurm.conf" SLURM_CLUSTER_NAME="$cluster"
  # -i: a fresh state (no old jobs); -D: in the foreground of the process launch started.
  launch slurmctld slurmctld -D -i -f "$dir/slurm.conf"
  launch slurmd slurmd -D -N localhost -f "$dir/slurm.conf"

  local state="" deadline=$((SECONDS + up_within_s))
  while [ $SECONDS -lt $deadline ]; do
    alive slurmctld || cannot_start "slurmctld stopped while starting"
    alive slurmd || cannot_start "slurmd stopped while starting"
    state=$(timeout 2 sinfo -h -n localhost -o %T 2>/dev/null)
    [ "$state" = idle ] && break
    sleep 0.1
  done
  [ "$state" = idle ] || cannot_start "the node is not idle after ${up_within_s} s (sinfo: '${state:-no answer}')"
  if [ -n "$owner" ]; then
    # Without the cluster's name in its environment: stop does not take it for a job of the cluster.
    # shellcheck disable=SC2016  # the watcher's own arguments
    env -u SLURM_CONF -u SLURM_CLUSTER_NAME setsid bash -c \
      'while kill -0 "$1" 2>/dev/null; do sleep 1; done; exec bash "$2" stop "$3"' \
      watch "$owner" "$0" "$dir" >/dev/null 2>&1 </dev/null &
    echo $! >"$dir/watcher.pid"
  fi
  echo "SLURM_CONF=$dir/slurm.conf"
}

parent_of() { sed 's/.*) [A-Za-z] \([0-9]*\).*/\1/' "/proc/$1/stat" 2>/dev/null; }

# Whether $1 is this script, one of its children, or one of its callers (which may have
# SLURM_CONF set to talk to the cluster, and are not the cluster's).
related_to_this_script() {
  local pid=$1 here=$$
  while [ -n "$here" ] && [ "$here" -gt 1 ]; do
    [ "$here" = "$pid" ] && return 0
    here=$(parent_of "$here")
  done
  while [ -n "$pid" ] && [ "$pid" -gt 1 ]; do
    [ "$pid" = $$ ] && return 0
    pid=$(parent_of "$pid")
  done
  return 1
}

# The processes whose environment holds this cluster's name: the daemons and their job steps
# (started with it) and the jobs (Slurm sets it for them). Only one's own are readable.
processes_of_cluster() {
  local file pid cluster
  cluster=$(cat "$dir/cluster_name" 2>/dev/null) || return 0
  grep -lxzF "SLURM_CLUSTER_NAME=$cluster" /proc/[0-9]*/environ 2>/dev/null | while read -r file; do
    pid=${file#/proc/}
    pid=${pid%/environ}
    related_to_this_script "$pid" || echo "$pid"
  done
}

# Sends TERM to the daemons named, waits for them, and KILLs whoever is still there.
end_daemons() {
  local name pid pids=() running
  for name in "$@"; do
    [ -f "$dir/$name.pid" ] && pids+=("$(cat "$dir/$name.pid")")
    rm -f "$dir/$name.pid"
  done
  [ ${#pids[@]} -gt 0 ] || return 0
  kill -TERM "${pids[@]}" 2>/dev/null
  for _ in $(seq $((down_within_s * 10))); do
    running=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && running=1; done
    [ $running = 0 ] && break
    sleep 0.1
  done
  kill -KILL "${pids[@]}" 2>/dev/null
}

stop() {
  [ -d "$dir" ] || return 0
  dir=$(cd "$dir" && pwd)
  if alive slurmctld; then
    export SLURM_CONF="$dir/slurm.conf"
    timeout 5 scancel --quiet --full --user="$(id -un)" 2>/dev/null
    for _ in $(seq $((down_within_s * 10))); do
      [ -z "$(timeout 2 squeue -h -o %i -t PENDING,CONFIGURING,RUNNING,SUSPENDED,COMPLETING 2>/dev/null)" ] && break
      sleep 0.1
    done
  fi
  # The watcher of the owner, unless this is it.
  if [ -f "$dir/watcher.pid" ] && [ "$(cat "$dir/watcher.pid")" != $$ ]; then end_daemons watcher; fi
  rm -f "$dir/watcher.pid"
  # Slurm's daemons together, then munged, which they use until they end.
  end_daemons slurmd slurmctld
  end_daemons munged
  # What the daemons left: job steps and jobs still running.
  local left=()
  mapfile -t left < <(processes_of_cluster)
  if [ ${#left[@]} -gt 0 ]; then
    kill -TERM "${left[@]}" 2>/dev/null
    sleep 1
    mapfile -t left < <(processes_of_cluster)
    [ ${#left[@]} -gt 0 ] && kill -KILL "${left[@]}" 2>/dev/null
  fi
  # The next start may use the folder again.
  rm -f "$dir/slurm.conf" "$dir/cluster_name"
  return 0
}

case "$action" in
  start) start ;;
  stop) stop ;;
  *) usage ;;
esac
