#!/usr/bin/env bash
# A one-node Slurm cluster on localhost for the Slurm executor's tests (server/tests/it/slurm.rs):
# installs Debian's slurm-wlm and munge when missing (needs root), writes a slurm.conf for
# this host, and starts munged, slurmctld and slurmd. Idempotent: exits 0 at once when
# `sinfo` already reports an idle or busy node. `.ci/run` runs it; the test runs it too.
set -euo pipefail

ready() { sinfo -h -o '%T' 2>/dev/null | grep -Eq '^(idle|mixed|allocated|completing)'; }
if command -v sinfo >/dev/null 2>&1 && pgrep -x slurmd >/dev/null && pgrep -x slurmctld >/dev/null && ready; then exit 0; fi

if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  if [ "$(id -u)" != 0 ]; then echo "slurm.sh: slurm-wlm/munge missing and not root" >&2; exit 1; fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi
if [ "$(id -u)" != 0 ]; then echo "slurm.sh: starting the daemons needs root" >&2; exit 1; fi

host=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge /var/lib/munge /var/log/munge
# MinJobAge keeps a finished job in `scontrol show job` for 10 minutes: without slurmdbd
# there is no sacct, and the executor reads the final state from scontrol instead.
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=grainflow-ci
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
MinJobAge=600
KillWait=5
InactiveLimit=0
SlurmdTimeout=30
MpiDefault=none
NodeName=${host} NodeAddr=127.0.0.1 CPUs=${cpus} RealMemory=${mem} State=UNKNOWN
PartitionName=debug Nodes=${host} Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE:4
CONF
# No cgroup.conf: slurmd autodetects cgroup v1/v2 and, with proctrack/linuxproc and
# task/none, needs no cgroup hierarchy of its own (works in a container).

if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
fi
chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
chmod 0400 /etc/munge/munge.key
if ! pgrep -x munged >/dev/null; then
  if id munge >/dev/null 2>&1; then
    su -s /bin/sh munge -c /usr/sbin/munged || /usr/sbin/munged --force
  else
    /usr/sbin/munged --force
  fi
fi
pgrep -x slurmctld >/dev/null || /usr/sbin/slurmctld || echo "slurm.sh: slurmctld did not start" >&2
pgrep -x slurmd >/dev/null || /usr/sbin/slurmd || echo "slurm.sh: slurmd did not start" >&2
for _ in $(seq 1 30); do
  ready && { sinfo; exit 0; }
  scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
  sleep 1
done
echo "slurm.sh: the node never became ready" >&2
sinfo >&2 || true
tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
exit 1
