#!/usr/bin/env bash
# The real-Slurm test (CTest label slurm; docs/distributed.md). Usage:
#   slurm_test.sh LENSRENDER SAME_PIXELS SCENE
# 1. Installs slurm-wlm and munge when missing (apt-get update first when the package lists
#    are empty; no service is started by the packages: policy-rc.d says so while installing).
# 2. Starts munged, slurmctld and slurmd in the foreground from a temporary folder, with a
#    generated key and slurm.conf: one node (this host, its cores), free ports, root.
# 3. Renders the default scene as 4 shards through `lensrender slurm` and checks the merged
#    image against the single-process render, bit for bit.
# 4. Submits a second render, kills one running task (SIGKILL: a crashed node), checks that
#    the merge job never runs, re-runs the same command, checks that it submits only the
#    missing shard and that the merged image equals the single-process render.
# 5. Cancels whatever is left of its jobs, stops exactly the daemons it started (by pid) and
#    removes the folder, then checks that no process of its cluster is left (slurmstepd and
#    job processes carry SLURM_CONF=<its folder>/slurm.conf). Every wait and command is
#    bounded, and all of them together by one deadline (LR_SLURM_TEST_BUDGET_S, default
#    1000 s; CTest's TIMEOUT is 1200 s, so the cleanup still runs). Exit 77 (CTest: skipped) without root or
#    apt-get, unless LR_REQUIRE_SLURM_TEST=1 (CI), which makes that a failure.
set -euo pipefail
lensrender=$1 same_pixels=$2 scene=$3
deadline=$((SECONDS + ${LR_SLURM_TEST_BUDGET_S:-1000}))

skip() {
  echo "slurm test: $1"
  if [ "${LR_REQUIRE_SLURM_TEST:-0}" = 1 ]; then exit 1; fi
  exit 77
}
[ "$(id -u)" -eq 0 ] || skip "needs root (it starts munged, slurmctld and slurmd); skipped"
command -v apt-get >/dev/null || command -v slurmctld >/dev/null || skip "no apt-get to install Slurm with; skipped"

log() { printf 'slurm test: %s (%d s)\n' "$1" "$SECONDS"; }
fail() {
  echo "slurm test: FAILED: $1" >&2
  exit 1
}

install_slurm() {
  local missing=() p
  for p in slurm-wlm munge; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  ((${#missing[@]})) || return 0
  log "installing ${missing[*]}"
  if ! apt-cache show slurm-wlm >/dev/null 2>&1; then timeout 240 apt-get update -qq; fi
  local own_policy=0
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d
    chmod 755 /usr/sbin/policy-rc.d
    own_policy=1
  fi
  local rc=0
  DEBIAN_FRONTEND=noninteractive timeout 420 apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null || rc=$?
  if [ "$own_policy" = 1 ]; then rm -f /usr/sbin/policy-rc.d; fi
  [ "$rc" = 0 ] || fail "apt-get install ${missing[*]} failed ($rc)"
}
install_slurm

# Slurm's clients retry an unresponsive controller for long: each call gets 20 s at most.
for client in sinfo squeue scontrol scancel; do
  eval "$client() { timeout 20 $client \"\$@\"; }"
done

tmp=$(mktemp -d /tmp/lensrender_slurm.XXXXXX)
daemon_pids=()
# The processes slurmd started (slurmstepd and the job's own): they inherit SLURM_CONF from
# slurmd or sbatch; the job's ones also carry SLURM_JOB_ID (this script has no SLURM_JOB_ID).
cluster_processes() {
  local d pid env
  for d in /proc/[0-9]*; do
    pid=${d#/proc/}
    [ "$pid" != $$ ] && [ "$pid" != "$BASHPID" ] || continue
    env=$(tr '\0' '\n' 2>/dev/null <"$d/environ") || continue
    grep -qxF "SLURM_CONF=$tmp/slurm.conf" <<<"$env" || continue
    if [ "$(cat "$d/comm" 2>/dev/null)" = slurmstepd ] || grep -q '^SLURM_JOB_ID=' <<<"$env"; then
      printf '%s ' "$pid"
    fi
  done
}
stop_cluster_processes() {
  local pids
  pids=$(cluster_processes)
  [ -n "$pids" ] || return 0
  kill -"$1" $pids 2>/dev/null
  for _ in $(seq 1 20); do
    [ -z "$(cluster_processes)" ] && return 0
    sleep 0.25
  done
}
cleanup() {
  set +e
  if ((${#daemon_pids[@]} >= 2)); then
    local jobs
    jobs=$(squeue -h -o %A 2>/dev/null | sort -u)
    [ -z "$jobs" ] || scancel $jobs 2>/dev/null
    for _ in $(seq 1 40); do
      [ -z "$(squeue -h -o %A 2>/dev/null)" ] && break
      sleep 0.5
    done
  fi
  local i pid
  for ((i = ${#daemon_pids[@]} - 1; i >= 0; i--)); do
    pid=${daemon_pids[i]}
    kill "$pid" 2>/dev/null || continue
    for _ in $(seq 1 40); do
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.25
    done
    kill -9 "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  stop_cluster_processes TERM
  stop_cluster_processes KILL
  local left
  left=$(cluster_processes)
  if [ -n "$left" ]; then
    echo "slurm test: FAILED: processes of the test cluster still running: $left" >&2
    exit_code=1
  fi
  if [ "${LR_KEEP_SLURM_TEST_DIR:-0}" = 1 ]; then echo "slurm test: kept $tmp"; else rm -rf "$tmp"; fi
}
exit_code=0
trap 'rc=$?; cleanup; exit $((rc ? rc : exit_code))' EXIT

# Waits until `$@` succeeds, at most $timeout seconds and never past the test's deadline.
wait_for() {
  local timeout=$1 what=$2
  shift 2
  ((timeout <= deadline - SECONDS)) || timeout=$((deadline - SECONDS))
  local until=$((SECONDS + timeout))
  until "$@"; do
    ((SECONDS < until)) || fail "timed out after $timeout s waiting for $what"
    sleep 0.5
  done
}
# Runs `$@` with at most $1 seconds, never past the deadline (a render, an sbatch call).
bounded() {
  local limit=$1
  shift
  ((limit <= deadline - SECONDS)) || limit=$((deadline - SECONDS))
  ((limit > 0)) || fail "out of time before: $*"
  local rc=0
  timeout -k 5 "$limit" "$@" || rc=$?
  ((rc != 124 && rc != 137)) || fail "timed out after $limit s: $*"
  return "$rc"
}

free_port() {
  local port
  for port in $(shuf -i 20000-60000 -n 50); do
    (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null || { echo "$port"; return; }
  done
  fail "no free port"
}

# ---- munged, slurmctld, slurmd ----
host=$(hostname -s)
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/munge"
chmod 700 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
munged --foreground --force --key-file="$tmp/munge/munge.key" --socket="$tmp/munge/munge.socket" \
  --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/munge/munged.log" --seed-file="$tmp/munge/munged.seed" \
  >"$tmp/munged.out" 2>&1 &
daemon_pids+=($!)
wait_for 20 "munged's socket" test -S "$tmp/munge/munge.socket"

export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=lensrender-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge/munge.socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=lensrender Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -c -f "$SLURM_CONF" >"$tmp/slurmctld.out" 2>&1 &
daemon_pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$tmp/slurmd.out" 2>&1 &
daemon_pids+=($!)
node_idle() { sinfo -h -N -o %T 2>/dev/null | grep -qx idle; }
wait_for 90 "the node to be idle (logs: $tmp/slurm*.log)" node_idle
log "cluster up: munged, slurmctld, slurmd (pids ${daemon_pids[*]})"

# ---- helpers ----
# "submitted job array 12 (...) and merge job 13" -> "12 13"; "all ... merge job 14" -> "14"
job_ids() { grep -oE '(job array|merge job) [0-9]+' "$1" | grep -oE '[0-9]+' | tr '\n' ' '; }
jobs_gone() { [ -z "$(squeue -h -j "$1" -o %A 2>/dev/null)" ]; }
job_state() { scontrol show job "$1" 2>/dev/null | grep -oE 'JobState=[A-Z_]+' | head -1 | cut -d= -f2; }

# ---- 1. four shards of the default scene, merged, against one process ----
args=("$scene" --resolution 64x40 --spp 8 --seed 1)
bounded 300 "$lensrender" "${args[@]}" -q -o "$tmp/single"
bounded 120 "$lensrender" slurm "${args[@]}" --shards 4 -o "$tmp/a/dof" | tee "$tmp/submit-a.txt"
read -r array merge <<<"$(job_ids "$tmp/submit-a.txt")"
[ -n "${merge:-}" ] || fail "no job ids in: $(cat "$tmp/submit-a.txt")"
wait_for 600 "jobs $array and $merge" jobs_gone "$array,$merge"
[ "$(job_state "$merge")" = COMPLETED ] || fail "merge job $merge: $(job_state "$merge"); $(cat "$tmp"/a/dof.slurm-*.log)"
"$same_pixels" "$tmp/single.exr" "$tmp/a/dof.exr" || fail "the merged EXR differs from the single-process render"
"$same_pixels" "$tmp/single.png" "$tmp/a/dof.png" || fail "the merged PNG differs from the single-process render"
log "4 shards through Slurm: merged image bit-identical to the single-process render"

# ---- 2. a task killed while running; the re-run submits only its shard ----
args=("$scene" --resolution 160x100 --spp 256 --seed 2 --threads 1)
bounded 120 "$lensrender" slurm "${args[@]}" --shards 4 -o "$tmp/b/dof" | tee "$tmp/submit-b.txt"
read -r array merge <<<"$(job_ids "$tmp/submit-b.txt")"
task_running() { [ "$(squeue -h -j "${array}_1" -o %T 2>/dev/null)" = RUNNING ]; }
wait_for 300 "task ${array}_1 to run" task_running
scancel --signal=KILL --full "${array}_1"
log "killed task ${array}_1 while it ran"
bounded 300 "$lensrender" "${args[@]}" -q -o "$tmp/single-b"  # the reference, while the other tasks run
array_done() { [ -z "$(squeue -h -j "$array" -o %A 2>/dev/null)" ]; }
wait_for 600 "the other tasks of $array" array_done
merge_blocked() { squeue -h -j "$merge" -o %r 2>/dev/null | grep -q DependencyNeverSatisfied; }
wait_for 60 "merge job $merge to wait for good" merge_blocked
scancel "$merge"
[ ! -e "$tmp/b/dof.exr" ] || fail "a merged image exists although a shard failed"
bounded 120 "$lensrender" slurm "${args[@]}" --shards 4 -o "$tmp/b/dof" | tee "$tmp/resubmit-b.txt"
grep -q "(1 of 4 shards)" "$tmp/resubmit-b.txt" || fail "the re-run should submit exactly the killed shard"
read -r array merge <<<"$(job_ids "$tmp/resubmit-b.txt")"
wait_for 600 "jobs $array and $merge" jobs_gone "$array,$merge"
[ "$(job_state "$merge")" = COMPLETED ] || fail "merge job $merge: $(job_state "$merge")"
"$same_pixels" "$tmp/single-b.exr" "$tmp/b/dof.exr" || fail "the re-run's merged EXR differs from the single-process render"
log "killed task re-run: merged image bit-identical to the single-process render"
