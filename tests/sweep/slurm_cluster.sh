#!/usr/bin/env bash
# A real single-node Slurm cluster for `adequa sweep submit --slurm` (issue 19, item 6), driven by
# the GoogleTest SweepSlurm.ARealSingleNodeClusterRunsTheSweep (tests/sweep/sweep_test.cpp).
#
#   tests/sweep/slurm_cluster.sh ADEQUA_BINARY WORK_DIR
#
# Exits 77 (the test reports it as skipped, with this script's last lines) when Slurm or munge is
# not installed (scripts/setup installs slurmctld, slurmd, slurm-client and munge) or when not
# root. Otherwise: writes a slurm.conf in WORK_DIR/cluster (SlurmUser=root, proctrack/linuxproc,
# task/none, select/cons_tres with CR_Core, one node with CPUs=$(nproc), state, spool and logs
# under WORK_DIR), starts munged as the munge user (unless one already answers), slurmctld and
# slurmd, waits for the node to be idle, and then:
#   1. runs a sweep of 8 jobs (a synthetic graph, the synthetic workload, RatSLAM on two small
#      rendered worlds; cpu and multicore) with `sweep run` and with `sweep submit --slurm`, and
#      checks that both collects hold the same jobs, the same counts and the same algorithm
#      outputs bit for bit;
#   2. a task made to fail (ADEQUA_SWEEP_FAIL) is reported by status and collect, and a second
#      submit submits that job alone, which then completes;
#   3. a task cancelled with `sweep cancel` (scancel) mid-run leaves no result.
# The daemons it started are stopped by their pids on exit (trap).
set -uo pipefail
ADEQUA=${1:?usage: slurm_cluster.sh ADEQUA_BINARY WORK_DIR}
WORK=${2:?usage: slurm_cluster.sh ADEQUA_BINARY WORK_DIR}
skip() { echo "SKIPPED: $*"; exit 77; }
fail() { echo "FAILED: $*"; exit 1; }
say() { echo "[slurm_cluster] $(date -u +%H:%M:%S) $*"; }

for p in slurmctld slurmd sbatch squeue sinfo scancel munged munge; do
  command -v "$p" >/dev/null 2>&1 || PATH=$PATH:/usr/sbin:/sbin command -v "$p" >/dev/null 2>&1 ||
    skip "$p not installed (scripts/setup installs slurmctld, slurmd, slurm-client and munge from scripts/packages.txt)"
done
export PATH=$PATH:/usr/sbin:/sbin
[ "$(id -u)" -eq 0 ] || skip "the single-node cluster runs its daemons as root (SlurmUser=root); run as root"
id munge >/dev/null 2>&1 || skip "no munge user (the munge package creates it)"

T=$WORK/cluster
rm -rf "$T"
mkdir -p "$T/state" "$T/spool" "$T/log"
HOST=$(hostname -s)
NCPU=$(nproc)
PIDS=()
cleanup() {
  for f in "$T/slurmd.pid" "$T/slurmctld.pid"; do
    if [ -s "$f" ]; then
      pid=$(cat "$f")
      kill "$pid" 2>/dev/null
      for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -9 "$pid" 2>/dev/null
    fi
  done
  for pid in "${PIDS[@]}"; do
    kill "$pid" 2>/dev/null
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  done
}
trap cleanup EXIT

# ---- munge -------------------------------------------------------------------------------------
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  if [ ! -s /etc/munge/munge.key ]; then
    say "creating /etc/munge/munge.key"
    mkdir -p /etc/munge
    if command -v mungekey >/dev/null 2>&1; then mungekey -c -k /etc/munge/munge.key; else dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none; fi
    chown munge:munge /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
  fi
  mkdir -p /run/munge /var/lib/munge /var/log/munge
  chown munge:munge /run/munge /var/lib/munge /var/log/munge
  chmod 0755 /run/munge
  runuser -u munge -- munged || fail "munged did not start"
  for _ in $(seq 1 50); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
  PIDS+=("$(cat /run/munge/munged.pid)")
  say "munged started (pid ${PIDS[0]})"
  munge -n | unmunge >/dev/null || fail "munge does not answer"
else
  say "munged already running: used, not stopped"
fi

# ---- slurm -------------------------------------------------------------------------------------
PORT=$((20000 + $$ % 20000))
cat >"$T/slurm.conf" <<EOF
ClusterName=adequa-ci
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
KillWait=5
MinJobAge=600
NodeName=$HOST CPUs=$NCPU State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$T/slurm.conf
slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start: $(tail -5 "$T/log/slurmctld.log")"
slurmd -f "$SLURM_CONF" || fail "slurmd did not start: $(tail -5 "$T/log/slurmd.log")"
idle=""
for _ in $(seq 1 120); do
  idle=$(sinfo -h -N -o "%T" 2>/dev/null | head -1)
  [ "$idle" = "idle" ] && break
  sleep 0.5
done
[ "$idle" = "idle" ] || fail "the node is not idle after 60 s (sinfo: '$idle'); $(tail -5 "$T/log/slurmctld.log")"
say "cluster up: node $HOST idle, $NCPU CPUs"

wait_jobs() {  # wait until none of the sweep's Slurm jobs is queued or running
  local n
  for _ in $(seq 1 "${2:-600}"); do
    n=$(squeue -h -r -j "$1" 2>/dev/null | wc -l)
    [ "$n" -eq 0 ] && return 0
    sleep 1
  done
  return 1
}
jobid_of() { "$ADEQUA" sweep status "$1" --out "$2" --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["submissions"][-1]["slurm_job_id"])'; }

# ---- 1. the same sweep locally and on Slurm ----------------------------------------------------
S=$WORK/sweep
mkdir -p "$S"
cat >"$S/g.json" <<'EOF'
{"format": "adequa.graph/1", "blocks": [
  {"id": "A", "kinds": ["cpu", "cpu_pool"], "params": {"spin_us": 400, "flops": 100000}},
  {"id": "B", "kinds": ["cpu", "cpu_pool"], "params": {"spin_us": 300}},
  {"id": "C", "kinds": ["cpu", "cpu_pool"], "params": {"spin_us": 200}}],
 "edges": [{"from": "A", "to": "B", "bytes": 4096}, {"from": "A", "to": "C", "bytes": 1024}]}
EOF
cat >"$S/sweep.json" <<'EOF'
{"format": "adequa.sweep/1", "name": "slurm-ci",
 "algorithms": [{"graph": "g.json"}, {"algorithm": "synth"}, {"algorithm": "ratslam", "preset": "new_college"}],
 "datasets": [{"render": {"kind": "panoramic", "frames": 24}, "seeds": [1, 2]}],
 "mappings": {"modes": ["cpu", "multicore"]},
 "protocol": {"runs": 2, "frames": 16, "warmup": 1}}
EOF
"$ADEQUA" sweep plan "$S/sweep.json" --out "$S/local" | tee "$S/plan.txt"
grep -q "8 jobs" "$S/plan.txt" || fail "expected 8 jobs"
say "sweep run (local reference)"
"$ADEQUA" sweep run "$S/sweep.json" --out "$S/local" -j 2 || fail "sweep run failed"
say "sweep submit --slurm"
"$ADEQUA" sweep submit "$S/sweep.json" --slurm --out "$S/slurm" --max-parallel "$NCPU" --time 0:20:00 || fail "submit failed"
J=$(jobid_of "$S/sweep.json" "$S/slurm")
[ -n "$J" ] || fail "no Slurm job id recorded"
grep -q -- "--array=0-7%$NCPU" "$S/slurm/slurm/submit-000.sh" || fail "the script's array is not 0-7%$NCPU"
say "waiting for Slurm job $J"
wait_jobs "$J" 900 || fail "Slurm job $J still queued after 15 min: $(squeue -r -j "$J")"
"$ADEQUA" sweep status "$S/sweep.json" --out "$S/slurm"
for o in local slurm; do "$ADEQUA" sweep collect "$S/sweep.json" --out "$S/$o" --no-plots || fail "collect $o"; done
/usr/bin/python3 - "$S/local/collect/results.json" "$S/slurm/collect/results.json" <<'EOF' || fail "collect of the Slurm run differs from sweep run's"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert set(a["jobs"]) == set(b["jobs"]), "job sets differ"
assert len(a["jobs"]) == 8, f'{len(a["jobs"])} jobs complete, expected 8'
cols = a["columns"]
def counts(r):  # (job, block, unit) -> n: how many invocations the records hold
    i = {c: k for k, c in enumerate(cols)}
    return {(x[i["job"]], x[i["block"]], x[i["unit"]]): x[i["value"]] for x in r["rows"] if x[i["statistic"]] == "n"}
ca, cb = counts(a), counts(b)
assert ca == cb, f"counts differ: {set(ca.items()) ^ set(cb.items())}"
assert len(a["rows"]) == len(b["rows"]), "row counts differ"
for j in a["jobs"]:
    ja, jb = a["jobs"][j], b["jobs"][j]
    assert ja["outputs_hash"] == jb["outputs_hash"], f"outputs of {j} ({ja['axes']}) differ: {ja['outputs']} vs {jb['outputs']}"
    assert ja["outputs"] == jb["outputs"], j
    assert ja["runs_complete"] == jb["runs_complete"] == 2, j
slurm_hosts = {b["jobs"][j]["host"] for j in b["jobs"]}
print(f"same 8 jobs, {len(ca)} counts and outputs bit for bit; Slurm ran on {sorted(slurm_hosts)}")
EOF
grep -q "SLURM_ARRAY\|array_job" "$S/slurm/jobs/"*/job.json || fail "the Slurm results do not record their array job"
renders=$(cat "$S/slurm/logs/"*.log | grep -c "rendering a panoramic dataset")
[ "$renders" -eq 2 ] || fail "the two worlds were rendered $renders times by the Slurm tasks, expected once each"

# ---- 2. a failing task is reported and re-submitted alone --------------------------------------
say "a task made to fail"
ADEQUA_SWEEP_FAIL=3 "$ADEQUA" sweep submit "$S/sweep.json" --slurm --out "$S/fail" --time 0:20:00 || fail "submit (fail) failed"
J2=$(jobid_of "$S/sweep.json" "$S/fail")
wait_jobs "$J2" 900 || fail "Slurm job $J2 still queued"
"$ADEQUA" sweep status "$S/sweep.json" --out "$S/fail" | tee "$S/fail-status.txt"
grep -q "7 complete, 1 failed" "$S/fail-status.txt" || fail "status does not report 7 complete, 1 failed"
"$ADEQUA" sweep collect "$S/sweep.json" --out "$S/fail" --no-plots | tee "$S/fail-collect.txt"
grep -q "failed .*ADEQUA_SWEEP_FAIL" "$S/fail-collect.txt" || fail "collect does not list the failed job and its reason"
grep -q "log: $S/fail/logs/" "$S/fail-collect.txt" || fail "collect does not give the failed job's log"
FAILED_ID=$(sed -n 4p "$S/fail/slurm/submit-000.jobs")
"$ADEQUA" sweep submit "$S/sweep.json" --slurm --out "$S/fail" --time 0:20:00 || fail "re-submit failed"
[ "$(wc -l <"$S/fail/slurm/submit-001.jobs")" -eq 1 ] || fail "the re-submission holds $(wc -l <"$S/fail/slurm/submit-001.jobs") jobs, expected 1"
[ "$(cat "$S/fail/slurm/submit-001.jobs")" = "$FAILED_ID" ] || fail "the re-submission is not the failed job"
grep -q -- "--array=0-0" "$S/fail/slurm/submit-001.sh" || fail "the re-submission's array is not 0-0"
J3=$(jobid_of "$S/sweep.json" "$S/fail")
wait_jobs "$J3" 600 || fail "Slurm job $J3 still queued"
"$ADEQUA" sweep collect "$S/sweep.json" --out "$S/fail" --no-plots | tee "$S/fail-collect2.txt"
grep -q "8 of 8 jobs complete, 0 failed, 0 missing" "$S/fail-collect2.txt" || fail "the re-submitted job did not complete"

# ---- 3. a task killed by scancel leaves no partial result --------------------------------------
say "a task cancelled mid-run"
cat >"$S/long.json" <<'EOF'
{"format": "adequa.sweep/1", "name": "slurm-ci-long",
 "algorithms": [{"graph": "g.json"}], "mappings": {"modes": ["cpu"]},
 "protocol": {"runs": 1, "frames": 1000000, "warmup": 0}}
EOF
"$ADEQUA" sweep submit "$S/long.json" --slurm --out "$S/long" || fail "submit (long) failed"
J4=$(jobid_of "$S/long.json" "$S/long")
LONG_ID=$(cat "$S/long/slurm/submit-000.jobs")
started=""
for _ in $(seq 1 120); do
  ls -d "$S/long/jobs/.$LONG_ID.tmp."* >/dev/null 2>&1 && started=1 && break
  sleep 0.5
done
[ -n "$started" ] || fail "the long task did not start"
sleep 1
"$ADEQUA" sweep cancel "$S/long.json" --out "$S/long" || fail "sweep cancel failed"
wait_jobs "$J4" 120 || fail "Slurm job $J4 not gone after scancel"
sleep 1
[ ! -e "$S/long/jobs/$LONG_ID" ] || fail "a cancelled task left a result folder"
"$ADEQUA" sweep collect "$S/long.json" --out "$S/long" --no-plots | tee "$S/long-collect.txt"
grep -q "0 of 1 jobs complete" "$S/long-collect.txt" || fail "collect counts the cancelled job"
say "all checks passed"
