#!/usr/bin/env bash
# make test-slurm: a real single-node SLURM (Debian's slurmctld/slurmd with munge) on this
# machine, a small two-job multirun of the robustness study through the submitit launcher, a
# sweep with a failing job, then the jobs, their steps and the daemons are stopped (and checked
# gone). Needs root and Debian's package registry; not part of the default test run. Exits
# non-zero on any failed check.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
work=$(mktemp -d /tmp/micropush-slurm.XXXXXX)
host=$(hostname)
say() { echo "test-slurm: $*"; }

# the job steps (slurmstepd) and their srun outlive slurmd when it is killed: cancel every job
# first, wait for the steps to end, then stop the daemons, then end any step process this run
# started that is still there
before_steps=$(pgrep -x 'slurmstepd|srun' || true)
ours() { for p in $(pgrep -x 'slurmstepd|srun' || true); do grep -qx "$p" <<<"$before_steps" || echo "$p"; done; }
stop() {
  if command -v scancel >/dev/null && [ -f "$work/slurmctld.pid" ]; then
    scancel --quiet --full --user="$(id -un)" 2>/dev/null || true
    for _ in $(seq 20); do [ -z "$(squeue -h 2>/dev/null)" ] && [ -z "$(ours)" ] && break; sleep 0.5; done
  fi
  for f in "$work"/slurmd.pid "$work"/slurmctld.pid; do
    [ -f "$f" ] && kill "$(cat "$f")" 2>/dev/null || true
  done
  [ -f "$work/munged.pid" ] && kill "$(cat "$work/munged.pid")" 2>/dev/null || true
  for _ in $(seq 30); do pgrep -x 'slurmctld|slurmd' >/dev/null || break; sleep 0.5; done  # they take a moment to exit
  left=$(ours)
  if [ -n "$left" ]; then
    say "ending $(wc -w <<<"$left") job-step process(es) that outlived slurmd"
    kill $left 2>/dev/null || true; sleep 1
    left=$(ours); [ -n "$left" ] && kill -9 $left 2>/dev/null || true
  fi
}
trap stop EXIT

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  say "installing slurm-wlm and munge (apt)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi

say "starting munge"
mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
[ -s /etc/munge/munge.key ] || dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
chown munge:munge /etc/munge/munge.key /run/munge /var/lib/munge /var/log/munge
chmod 400 /etc/munge/munge.key
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  su -s /bin/sh munge -c "/usr/sbin/munged --pid-file=/run/munge/munged.pid"
  cp /run/munge/munged.pid "$work/munged.pid" 2>/dev/null || true
  sleep 1
fi
munge -n | unmunge | grep -q Success

say "starting slurmctld and slurmd ($work)"
mkdir -p /etc/slurm "$work/spool" "$work/state"
rm -f /etc/slurm/cgroup.conf  # slurmd 22.05 will not start with CgroupPlugin=disabled; without the file it does
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=micropush
SlurmctldHost=$host
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmUser=root
ReturnToService=2
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmdSpoolDir=$work/spool
StateSaveLocation=$work/state
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
NodeName=$host CPUs=$(nproc) RealMemory=8000 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld
slurmd
for _ in $(seq 30); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 1; done
sinfo -h -o "%P %T %D"
srun -N1 hostname | grep -q "$host"

launcher=(hydra/launcher=slurm hydra.launcher.partition=debug hydra.launcher.timeout_min=20
          hydra.launcher.cpus_per_task=1 hydra.launcher.mem_gb=2)

say "a two-job multirun of the robustness study through submitit"
out="$work/robustness"
"$PY" -m micropush.run experiment=robustness stress=nominal,latency_2 controller=pid curve=clover \
  eval.episodes=2 task.max_steps=300 "${launcher[@]}" hydra.sweep.dir="$out"
n=$(ls "$out"/*/episodes.csv | wc -l)
[ "$n" -eq 2 ] || { say "FAILED: expected 2 episodes.csv, found $n"; exit 1; }
"$PY" - "$out" <<'PYCHECK'
import sys
import pandas as pd
from analysis.collect import collect
df = collect(sys.argv[1])
assert len(df) == 4 and set(df["stress.axis"]) == {"nominal", "latency"}, df[["stress.axis", "seed"]]
assert set(df["simulator.latency_steps"]) == {0, 2}
print("test-slurm: both jobs' results arrived:", ", ".join(f"{a}: {int(s)}/2" for a, s in df.groupby("stress.axis").success.sum().items()))
PYCHECK

say "the same sweep again: its finished jobs are kept, not rerun"
sums=$(md5sum "$out"/*/episodes.csv)
"$PY" -m micropush.run experiment=robustness stress=nominal,latency_2 controller=pid curve=clover \
  eval.episodes=2 task.max_steps=300 "${launcher[@]}" hydra.sweep.dir="$out" > "$work/rerun.out" 2>&1
# a SLURM job's own output is in its submitit log, not on this terminal
kept=$(cat "$out"/.submitit/*/*_log.out | grep -c "complete already" || true)
[ "$kept" -eq 2 ] || { say "FAILED: the rerun kept $kept of the 2 finished jobs"; cat "$work/rerun.out"; exit 1; }
[ "$(md5sum "$out"/*/episodes.csv)" = "$sums" ] || { say "FAILED: the rerun changed the results"; exit 1; }
say "both jobs were complete already; their episodes.csv are unchanged"

say "a sweep with a failing job"
bad="$work/failing"
set +e
"$PY" -m micropush.run -m controller=resrl controller.policy=resrl_clover_a015_s0,/nonexistent/policy.pt curve=clover \
  eval.episodes=1 task.max_steps=100 eval.progress=false "${launcher[@]}" hydra.sweep.dir="$bad" 2> "$work/failing.err"
rc=$?
set -e
[ "$rc" -ne 0 ] || { say "FAILED: the sweep with a failing job exited 0"; exit 1; }
grep -q "1 job(s) of the sweep failed" "$work/failing.err" || { say "FAILED: the failed job was not reported"; cat "$work/failing.err"; exit 1; }
[ "$(ls "$bad"/*/episodes.csv | wc -l)" -eq 1 ] || { say "FAILED: the good job's results are missing"; exit 1; }
grep -rq "no such file" "$bad"/*/error.txt || { say "FAILED: no error.txt with the reason"; exit 1; }
say "the failing job was reported (exit $rc) with its reason in error.txt; the other job's results are intact"

say "stopping the daemons and every job step"
stop
trap - EXIT
sleep 1
left=$(ours)
[ -z "$left" ] || { say "FAILED: job steps still running after the stop: $(ps -o pid=,args= -p ${left//$'\n'/,})"; exit 1; }
for d in slurmctld slurmd; do pgrep -x "$d" >/dev/null && { say "FAILED: $d still running"; exit 1; }; done
say "passed"
