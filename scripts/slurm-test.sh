#!/usr/bin/env bash
# A real Slurm on this machine, loopback only: runs the example job array
# (examples/slurm/sweep.sbatch, --array=1-4, each task `cosim run --shard auto`) and its
# dependent merge job (examples/slurm/merge.sbatch), and checks the merged sweep.csv,
# statistics.csv and sensitivity.csv against one unsharded `cosim run`, byte for byte.
#
# Installs Debian's slurm-wlm and munge with apt when slurmctld is missing (needs root), writes
# a one-node configuration for 127.0.0.1 into a mktemp folder, starts munged (on a private
# socket), slurmctld and slurmd there as its own background processes on ports of its own, and
# stops them by their PIDs when it ends, whether it passed or not. Every file it writes (slurm.conf,
# munge key and socket, state, logs, results) is under that folder, removed on success and kept
# for inspection on failure (KEEP=1 keeps it always).
#
#   bash scripts/slurm-test.sh
#
# Needs target/release/cosim and target/fmu/*.fmu (cargo build --release -p master;
# cargo xtask pack), or COSIM=/path/to/cosim. Settings: SLURM_TEST_PORT (slurmctld's port,
# slurmd takes the next one; default 16817), SLURM_TEST_TIMEOUT (seconds for the jobs; default 120).
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
START=$(date +%s.%N)
COSIM=${COSIM:-$ROOT/target/release/cosim}
STUDY=$ROOT/examples/slurm/ensemble.toml
PORT=${SLURM_TEST_PORT:-16817}
JOB_TIMEOUT=${SLURM_TEST_TIMEOUT:-120}
NODE=cosim-node

say() { printf 'slurm-test: %s\n' "$*"; }
die() { printf 'slurm-test: FAILED: %s\n' "$*" >&2; exit 1; }
elapsed() { awk -v a="$START" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }

[ -x "$COSIM" ] || die "no cosim binary at $COSIM (cargo build --release -p master, or set COSIM)"
for f in rotor pins controller; do
    [ -f "$ROOT/target/fmu/$f.fmu" ] || die "no target/fmu/$f.fmu (cargo xtask pack)"
done

# --- Everything under one temporary folder, and a trap that stops what was started ---------
TMP=$(mktemp -d /tmp/slurm-test.XXXXXX)
mkdir -p "$TMP"/{etc,munge,state,spool,log,work}
# munged wants its socket's folders searchable by all (clients connect as any user); the key
# itself is 0400.
chmod 755 "$TMP" "$TMP/munge"
PIDS=()  # started daemons, in start order
JOBS=()  # submitted job ids
policy=  # a policy-rc.d of ours, during the apt install

# Every process this script set going carries SLURM_TEST_DAEMON=$TMP in its environment: the
# daemons, their slurmstepd (one per job, started by slurmd, not its child), and the jobs'
# processes (sbatch passes the submitter's environment on). Zombies have no environment.
ours() {
    grep -lzxF "SLURM_TEST_DAEMON=$TMP" /proc/[0-9]*/environ 2>/dev/null | cut -d/ -f3 | sort -n || true
}
# ours() less the daemons and slurmctld's helper (slurmscriptd): slurmstepd and job processes.
others() {
    local p
    for p in $(ours); do
        case " ${PIDS[*]} " in
            *" $p "* | *" $(ps -o ppid= -p "$p" | tr -d ' ') "*) ;;
            *) echo "$p" ;;
        esac
    done
}

cleanup() {
    local rc=$? pid i
    set +e
    trap - EXIT INT TERM ERR
    [ -z "$policy" ] || rm -f "$policy"
    if [ "${#JOBS[@]}" -gt 0 ] && [ "${#PIDS[@]}" -ge 3 ] && kill -0 "${PIDS[1]}" 2>/dev/null; then
        # Jobs still queued or running (a failure, a timeout) go before the daemons do.
        scancel "${JOBS[@]}" 2>/dev/null
        timeout 15 bash -c 'while [ -n "$(squeue -h -j "$1" 2>/dev/null)" ]; do sleep 0.2; done' _ \
            "$(IFS=,; echo "${JOBS[*]}")"
    fi
    # A slurmstepd outlives its job by a moment; stopping slurmd under it would strand it.
    for _ in $(seq 100); do [ -z "$(others)" ] && break; sleep 0.1; done
    for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
        pid=${PIDS[i]}
        if kill -TERM "$pid" 2>/dev/null; then
            for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            if kill -0 "$pid" 2>/dev/null; then
                say "PID $pid did not stop on SIGTERM within 10 s: SIGKILL"
                kill -KILL "$pid" 2>/dev/null
            fi
        fi
        wait "$pid" 2>/dev/null
    done
    # Anything of ours still alive (a slurmstepd or job stuck past scancel): SIGKILL, by PID.
    for pid in $(ours); do
        say "PID $pid ($(cat /proc/"$pid"/comm 2>/dev/null)) outlived the daemons: SIGKILL"
        kill -KILL "$pid" 2>/dev/null
    done
    if [ "$rc" != 0 ]; then
        # The daemons' stderr (all they log, and what they say before their log file opens), the
        # jobs' output. The full logs are in $TMP/log.
        for f in "$TMP"/log/*.out "$TMP"/work/*.out; do
            [ -s "$f" ] || continue
            echo "----- $f (last 15 lines)" >&2
            tail -n 15 "$f" >&2
        done
        echo "slurm-test: FAILED after $(elapsed) s; files kept in $TMP" >&2
    elif [ "${KEEP:-0}" = 1 ]; then
        say "files kept in $TMP"
    else
        rm -rf "$TMP"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'echo "slurm-test: FAILED: line $LINENO: $BASH_COMMAND" >&2' ERR
trap 'echo "slurm-test: interrupted (SIGINT)" >&2; exit 130' INT
trap 'echo "slurm-test: interrupted (SIGTERM)" >&2; exit 143' TERM

# --- Slurm and munge, from Debian's packages when missing -----------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null ||
    ! command -v munged >/dev/null; then
    [ "$(id -u)" = 0 ] || die "slurm-wlm and munge are not installed, and installing them needs root"
    say "installing slurm-wlm and munge with apt-get"
    # Packages must not start their services (munge's would run system-wide): a policy-rc.d that
    # forbids it, only for the install and only when the machine has none.
    if [ ! -e /usr/sbin/policy-rc.d ]; then
        printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d && chmod 755 /usr/sbin/policy-rc.d
        policy=/usr/sbin/policy-rc.d
    fi
    apt_rc=0
    {
        apt-get -o DPkg::Lock::Timeout=120 update -q &&
            DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=120 install -y -q \
                --no-install-recommends slurm-wlm munge
    } >"$TMP/log/apt.log" 2>&1 || apt_rc=$?
    [ -z "$policy" ] || rm -f "$policy"
    policy=
    if [ "$apt_rc" != 0 ]; then
        tail -n 30 "$TMP/log/apt.log" >&2
        die "apt-get install slurm-wlm munge failed (exit $apt_rc)"
    fi
    say "installed in $(elapsed) s"
fi
VERSION=$(slurmctld -V)
say "$VERSION, $(munged -V 2>&1 | head -n 1)"
# "slurm 23.02.1", or Debian's "slurm-wlm 22.05.8". Tested with 22.05; the configuration
# below needs at least 20.02 (AuthInfo=socket=, cons_tres, NoCtldInAddrAny).
major=$(sed -n 's/^slurm[^ ]* \([0-9]*\)\..*/\1/p' <<<"$VERSION")
[ -n "$major" ] || die "unexpected slurmctld -V output: $VERSION"
[ "$major" -ge 20 ] || die "$VERSION is too old: needs Slurm >= 20.02"

# --- A private cluster in the temporary folder ------------------------------------------------
if (: </dev/tcp/127.0.0.1/"$PORT") 2>/dev/null || (: </dev/tcp/127.0.0.1/"$((PORT + 1))") 2>/dev/null; then
    die "port $PORT or $((PORT + 1)) on 127.0.0.1 is in use (another Slurm?): set SLURM_TEST_PORT"
fi
# munge: a key of its own, a socket of its own (slurm.conf's AuthInfo points every Slurm
# command and daemon at it), never the system's /run/munge.
SOCKET=$TMP/munge/munge.socket
dd if=/dev/urandom of="$TMP/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$TMP/munge/munge.key"
SLURM_TEST_DAEMON=$TMP setsid munged --foreground --socket="$SOCKET" --key-file="$TMP/munge/munge.key" \
    --pid-file="$TMP/munge/munged.pid" --log-file="$TMP/log/munged.log" \
    --seed-file="$TMP/munge/munged.seed" >"$TMP/log/munged.out" 2>&1 &
PIDS+=($!)
timeout 15 bash -c 'until [ -S "$1" ]; do kill -0 "$2" || exit 1; sleep 0.1; done' _ "$SOCKET" "${PIDS[0]}" ||
    die "munged did not open $SOCKET"
echo probe | munge --socket="$SOCKET" | unmunge --socket="$SOCKET" >/dev/null || die "munge/unmunge round trip failed"

CPUS=$(nproc)
MEM_MB=$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
export SLURM_CONF=$TMP/etc/slurm.conf
cat >"$SLURM_CONF" <<CONF
# One node, loopback only, everything under $TMP (written by scripts/slurm-test.sh).
ClusterName=cosimtest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
CommunicationParameters=NoInAddrAny,NoCtldInAddrAny
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$SOCKET
CredType=cred/munge
StateSaveLocation=$TMP/state
SlurmdSpoolDir=$TMP/spool
SlurmctldPidFile=$TMP/slurmctld.pid
SlurmdPidFile=$TMP/slurmd.pid
SlurmctldLogFile=$TMP/log/slurmctld.log
SlurmdLogFile=$TMP/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig=$TMP/etc/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmdParameters=config_overrides
MpiDefault=none
ReturnToService=2
MailProg=/bin/true
MinJobAge=600
KillWait=5
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=localhost CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=test Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
CONF
: >"$TMP/etc/plugstack.conf"

# With NoInAddrAny/NoCtldInAddrAny the daemons bind to the address their host name resolves to:
# in a UTS namespace of their own that name is `localhost`, so 127.0.0.1 whatever this machine
# is called (the check below refuses anything else). unshare and sh exec, so $! is the daemon.
LOCAL=()
if unshare --uts -- true 2>/dev/null; then
    LOCAL=(unshare --uts -- sh -c 'hostname localhost && exec "$@"' sh)
fi
SLURM_TEST_DAEMON=$TMP setsid "${LOCAL[@]}" slurmctld -D -i -f "$SLURM_CONF" >"$TMP/log/slurmctld.out" 2>&1 &
PIDS+=($!)
timeout 30 bash -c 'until scontrol ping 2>/dev/null | grep -q "is UP"; do kill -0 "$1" || exit 1; sleep 0.2; done' \
    _ "${PIDS[1]}" || die "slurmctld did not come up on 127.0.0.1:$PORT"
SLURM_TEST_DAEMON=$TMP setsid "${LOCAL[@]}" slurmd -D -N "$NODE" -f "$SLURM_CONF" >"$TMP/log/slurmd.out" 2>&1 &
PIDS+=($!)
timeout 30 bash -c 'until [ "$(sinfo -h -n "$1" -o %T 2>/dev/null)" = idle ]; do kill -0 "$2" || exit 1; sleep 0.2; done' \
    _ "$NODE" "${PIDS[2]}" || die "node $NODE did not become idle (sinfo: $(sinfo -h -n "$NODE" -o '%T %E' 2>&1))"
say "munged, slurmctld, slurmd up (PIDs ${PIDS[*]}) on 127.0.0.1:$PORT-$((PORT + 1)) after $(elapsed) s"

# Loopback only: every socket our daemons listen on is bound to 127.0.0.1 (or a Unix socket).
if command -v ss >/dev/null; then
    listening=
    for pid in "${PIDS[@]}"; do
        addrs=$(ss -Hltnp 2>/dev/null | awk -v p="pid=$pid," 'index($0, p) { print $4 }' | sort -u | tr '\n' ' ')
        for a in $addrs; do
            case "$a" in 127.0.0.1:*) ;; *) die "PID $pid listens on $a, not only on 127.0.0.1" ;; esac
        done
        listening="$listening${addrs}"
    done
    say "TCP listeners of the daemons: ${listening:-none}"
fi

# --- The example array and its merge, submitted as a user would ------------------------------
OUT=$TMP/results/slurm
# From a folder under $TMP, so that the jobs' logs (--output=cosim-*-%A_%a.out) land there.
submitted=$(cd "$TMP/work" && SLURM_TEST_DAEMON=$TMP COSIM=$COSIM STUDY=$STUDY OUT=$OUT \
    bash "$ROOT/examples/slurm/sweep.sbatch") ||
    die "submitting examples/slurm/sweep.sbatch failed: $submitted"
echo "$submitted" | sed 's/^/  /'
ARRAY_JOB_ID=$(sed -n 's/^ARRAY_JOB_ID=\([0-9]*\)$/\1/p' <<<"$submitted")
MERGE_JOB_ID=$(sed -n 's/^MERGE_JOB_ID=\([0-9]*\)$/\1/p' <<<"$submitted")
[ -n "$ARRAY_JOB_ID" ] && [ -n "$MERGE_JOB_ID" ] || die "no job ids in sbatch's answer"
JOBS=("$ARRAY_JOB_ID" "$MERGE_JOB_ID")

state() { scontrol show job -o "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2; }
deadline=$(($(date +%s) + JOB_TIMEOUT))
while :; do
    merge_state=$(state "$MERGE_JOB_ID")
    case "$merge_state" in
        COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE | PREEMPTED) break ;;
    esac
    [ "$(date +%s)" -lt "$deadline" ] ||
        die "the jobs did not finish within $JOB_TIMEOUT s (squeue: $(squeue -h -o '%i %T %r' | tr '\n' ';'))"
    sleep 0.5
done
tasks=$(state "$ARRAY_JOB_ID" | sort | uniq -c | awk '{ printf "%s%d %s", sep, $1, $2; sep = ", " }')
say "array job $ARRAY_JOB_ID: $tasks; merge job $MERGE_JOB_ID: $merge_state ($(elapsed) s)"
[ "$(state "$ARRAY_JOB_ID" | grep -c '^COMPLETED$')" = 4 ] || die "not all 4 array tasks COMPLETED: $tasks"
[ "$merge_state" = COMPLETED ] || die "the merge job ended $merge_state"
for i in 1 2 3 4; do
    [ -f "$OUT/shard-$i/sweep-shard-$i-of-4.csv" ] || die "task $i wrote no $OUT/shard-$i/sweep-shard-$i-of-4.csv"
done

# --- The same study on one machine, and the comparison -------------------------------------
"$COSIM" -q run "$STUDY" --out "$TMP/results/single" >"$TMP/log/single.out" 2>&1 ||
    die "the unsharded cosim run failed (log $TMP/log/single.out)"
for f in sweep.csv statistics.csv sensitivity.csv; do
    a=$TMP/results/single/$f b=$OUT/shard-1/$f
    if [ -e "$a" ] || [ -e "$b" ]; then
        cmp "$a" "$b" || die "$f of the Slurm run differs from the unsharded run's"
        say "$f: identical ($(($(wc -l <"$a") - 1)) rows)"
    fi
done
[ "$(($(wc -l <"$OUT/shard-1/sweep.csv") - 1))" = 16 ] || die "the merged sweep.csv has not 16 cases"
say "passed in $(elapsed) s"
