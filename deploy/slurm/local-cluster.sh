#!/usr/bin/env bash
# A single-node Slurm on this machine, for the sweep's end-to-end test (tests/tests/slurm.rs)
# and for trying deploy/slurm/sweep.sbatch: munged, slurmctld and slurmd on localhost with
# all of its CPUs, as root, no systemd, no cgroups, no accounting.
#
#   deploy/slurm/local-cluster.sh install   # apt-get: slurmd slurmctld slurm-client munge
#   deploy/slurm/local-cluster.sh start     # idempotent; waits until the node is idle
#   deploy/slurm/local-cluster.sh stop      # stops the three daemons by their pids
#
# It writes /etc/slurm/slurm.conf and /etc/munge/munge.key only if they are absent or its
# own (marked); a machine with a Slurm of its own is left alone (start and stop say so).
set -euo pipefail

CONF=/etc/slurm/slurm.conf
MARK="# written by eddy deploy/slurm/local-cluster.sh"
PIDS=(/run/slurmd.pid /run/slurmctld.pid /run/munge/munged.pid)

ours() { [[ ! -e $CONF ]] || grep -qF "$MARK" "$CONF"; }
alive() { [[ -f $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null; }

case "${1:-}" in
  install)
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v sbatch >/dev/null \
      && command -v munged >/dev/null; then
      exit 0
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq slurmd slurmctld slurm-client munge >/dev/null
    ;;
  start)
    if ! ours; then
      echo "local-cluster: $CONF is not ours; using the Slurm that is there" >&2
      exit 0
    fi
    host=$(hostname -s)
    cpus=$(nproc)
    if [[ ! -s /etc/munge/munge.key ]]; then
      mkdir -p /etc/munge
      dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
    mkdir -p /run/munge /var/log/munge /var/lib/munge && chown munge:munge /run/munge /var/log/munge /var/lib/munge
    alive /run/munge/munged.pid || runuser -u munge -- munged --force
    mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
    cat > "$CONF" <<CONF
$MARK
ClusterName=eddy
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    # -c: a fresh controller state, no jobs left over from an earlier start.
    alive /run/slurmctld.pid || slurmctld -c
    alive /run/slurmd.pid || slurmd
    for _ in $(seq 1 60); do
      if sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then
        exit 0
      fi
      scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
      sleep 0.5
    done
    echo "local-cluster: the node did not come up:" >&2
    sinfo >&2 || true
    exit 1
    ;;
  stop)
    if ! ours; then
      echo "local-cluster: $CONF is not ours; not stopping anything" >&2
      exit 0
    fi
    for pidfile in "${PIDS[@]}"; do
      if alive "$pidfile"; then
        pid=$(cat "$pidfile")
        kill "$pid"
        for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      fi
    done
    ;;
  status)
    for pidfile in "${PIDS[@]}"; do
      if alive "$pidfile"; then echo "$pidfile: running ($(cat "$pidfile"))"; else echo "$pidfile: not running"; fi
    done
    ;;
  *)
    echo "usage: local-cluster.sh install|start|stop|status" >&2
    exit 2
    ;;
esac
