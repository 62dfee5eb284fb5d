#!/usr/bin/env bash
# Installs and starts a single-node Slurm on this Debian machine (root): Debian's
# slurm-wlm and munge packages, a slurm.conf for this host (its CPUs and memory as
# `slurmd -C` sees them, one partition), then munged, slurmctld and slurmd, and waits
# until the node is idle. Idempotent: what is installed, configured or running is kept.
#
#   scripts/slurm/single-node-setup.sh          # install, configure, start
#   scripts/slurm/single-node-setup.sh --stop   # stop the three daemons (by their pid files)
#
# The configuration needs no cgroups (ProctrackType=proctrack/linuxproc: jobs are tracked
# by process parentage; TaskPlugin=task/affinity: each task is bound to its allocated
# CPUs with sched_setaffinity), so it runs in containers and sandboxes too. It is a test
# bed, not a production cluster: no accounting database (job completions go to
# /var/log/slurm/jobcomp.log), no memory enforcement.
set -euo pipefail
USAGE="scripts/slurm/single-node-setup.sh [--stop]"
source "$(dirname "${BASH_SOURCE[0]}")/../lib-cli.sh"

STOP=0
while (($#)); do
  case "$1" in
    --stop) STOP=1; shift ;;
    -h | --help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
[[ $(id -u) == 0 ]] || { echo "single-node-setup: run as root (it installs packages and starts daemons)" >&2; exit 2; }
CONF=/etc/slurm/slurm.conf
LOGS=/var/log/slurm

# Stops a daemon by its pid file: stop_daemon NAME PIDFILE
stop_daemon() {
  local pid
  [[ -f $2 ]] || return 0
  pid=$(cat "$2")
  if kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid"
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    echo "single-node-setup: stopped $1 (pid $pid)"
  fi
  rm -f "$2"
}
if ((STOP)); then
  stop_daemon slurmd /run/slurmd.pid
  stop_daemon slurmctld /run/slurmctld.pid
  stop_daemon munged /run/munge/munged.pid
  exit 0
fi

# 1. Packages.
missing=()
for p in slurm-wlm munge; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "single-node-setup: installing ${missing[*]}"
  apt-get update -qq
  # policy-rc.d 101: the packages' scripts must not start the daemons (this script does).
  had_policy=0
  [[ -e /usr/sbin/policy-rc.d ]] && had_policy=1
  ((had_policy)) || { printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d; chmod +x /usr/sbin/policy-rc.d; }
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  ((had_policy)) || rm -f /usr/sbin/policy-rc.d
fi
echo "single-node-setup: $(slurmd -V), munge $(dpkg-query -W -f='${Version}' munge)"

# Starts a daemon without the file descriptors this script inherited (above 2): a daemon
# keeps what it is given open for its lifetime, so a lock held by the caller (flock's, a
# pipe of a test's log) would stay held after the caller ends. munged does not close
# them itself. detached CMD ARGS...
detached() {
  (
    for fd in $(ls /proc/$BASHPID/fd); do
      ((fd > 2)) && eval "exec $fd>&-"
    done
    exec "$@"
  )
}

# 2. Munge: its key (made by the package, or here) and its daemon.
if [[ ! -s /etc/munge/munge.key ]]; then
  mungekey --create --keyfile=/etc/munge/munge.key
  chown munge:munge /etc/munge/munge.key
  chmod 400 /etc/munge/munge.key
fi
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  detached runuser -u munge -- /usr/sbin/munged
  for _ in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
fi
munge -n | unmunge >/dev/null || { echo "single-node-setup: munged does not answer" >&2; exit 1; }

# 3. slurm.conf for this host (kept if it exists: delete it to write it again).
HOST=$(hostname -s)
if [[ ! -f $CONF ]]; then
  node=$(slurmd -C | head -1)
  [[ $node == NodeName=$HOST* ]] || { echo "single-node-setup: slurmd -C says '$node', not this host $HOST" >&2; exit 1; }
  mkdir -p /etc/slurm
  cat >"$CONF" <<EOF
# Single-node Slurm for toast-rt's tests, written by scripts/slurm/single-node-setup.sh.
ClusterName=toast-single
SlurmctldHost=$HOST
SlurmUser=slurm
AuthType=auth/munge
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/lib/slurm/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOGS/slurmctld.log
SlurmdLogFile=$LOGS/slurmd.log
# No cgroups: processes tracked by parentage, tasks bound to their CPUs by affinity.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/affinity
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
KillWait=10
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$LOGS/jobcomp.log
$node State=UNKNOWN
PartitionName=main Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
  echo "single-node-setup: wrote $CONF ($node)"
fi
mkdir -p /var/lib/slurm/slurmctld /var/lib/slurm/slurmd "$LOGS"
chown slurm:slurm /var/lib/slurm/slurmctld "$LOGS"

# 4. The daemons (each daemonizes and writes its pid file).
running() { [[ -f $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null; }
running /run/slurmctld.pid || detached slurmctld
running /run/slurmd.pid || detached slurmd
for _ in $(seq 100); do
  state=$(sinfo -h -n "$HOST" -o %T 2>/dev/null || true)
  [[ $state == idle || $state == mixed || $state == allocated ]] && break
  sleep 0.2
done
[[ $state == idle || $state == mixed || $state == allocated ]] ||
  { echo "single-node-setup: node $HOST is '${state:-not answering}'; see $LOGS/slurmctld.log and slurmd.log" >&2; exit 1; }
echo "single-node-setup: Slurm up: $(sinfo -h -o '%P %D node(s) %c CPUs %m MB %T' | head -1) ($SECONDS s)"
