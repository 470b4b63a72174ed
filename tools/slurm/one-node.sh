#!/usr/bin/env bash
# A real one-node Slurm cluster on localhost for tests that submit jobs (arrays, dependencies)
# to a real scheduler. Everything of one cluster lives in one scratch directory DIR.
#
#   tools/slurm/one-node.sh start DIR   # silent on success; then `source DIR/env`
#   tools/slurm/one-node.sh stop DIR    # idempotent
#
# Exit codes: 0 ok; 1 the cluster did not come up (the message carries the daemon log tails);
# 2 this machine cannot run it (not root, or Slurm/munge not installed): a test skips on 2.
#
# Why it is built this way (see README.md beside this file):
# - No existing Slurm config is used: DIR/slurm.conf is generated, state/spool/logs/pid files all
#   live in DIR, so two clusters (two DIRs) can run side by side.
# - Ports: SlurmctldPort and SlurmdPort are picked free at each fresh start, below the kernel's
#   ephemeral range (so outgoing connections do not take them), so neither a second harness nor a
#   leftover daemon of an earlier DIR clashes with this one.
# - The controller and the node talk over 127.0.0.1 only (SlurmctldHost=H(127.0.0.1), NodeAddr).
# - munged is shared by the whole machine (one socket in /run/munge): it is started only if it
#   is not answering, and stopped again only if a start of this script started it and no
#   slurmctld/slurmd is left running anywhere on the machine.
set -euo pipefail
PATH=$PATH:/usr/sbin:/sbin  # slurmctld, slurmd and munged live in /usr/sbin

me=one-node.sh
timeout_s=${ONE_NODE_SLURM_TIMEOUT:-60}          # how long start waits for the cluster [s]
munge_marker=/run/munge/started-by-one-node-slurm # "a start of this script launched munged"

usage() {
    echo "usage: $0 start|stop DIR" >&2
    exit 64
}
die() {
    echo "$me: $*" >&2
    exit 1
}
cannot_run() {
    echo "$me: cannot run a local Slurm here: $*" >&2
    exit 2
}

# is_proc PID NAME: PID is a live process called NAME; not a zombie (a killed daemon stays one
# until init reaps it, and still looks alive to kill -0)
is_proc() {
    local stat state
    read -r stat 2>/dev/null <"/proc/$1/stat" || return 1
    # /proc/PID/stat is "PID (COMM) STATE ...", COMM may hold spaces and parentheses
    state=${stat##*) }
    stat=${stat#*(}
    [ "${stat%) *}" = "$2" ] && [ "${state%% *}" != Z ]
}

# alive PIDFILE NAME: the pid in PIDFILE is a live NAME (the name guards against a reused pid)
alive() {
    local pid
    pid=$(cat "$1" 2>/dev/null) || return 1
    [ -n "$pid" ] && is_proc "$pid" "$2"
}

# any_running NAME...: some live process on the machine is called one of NAME
any_running() {
    local p n
    for p in /proc/[0-9]*; do
        for n in "$@"; do is_proc "${p#/proc/}" "$n" && return 0; done
    done
    return 1
}

# stop_pid PIDFILE NAME: TERM, wait up to 10 s, then KILL; removes the pid file
stop_pid() {
    local pid i
    if alive "$1" "$2"; then
        pid=$(cat "$1")
        kill "$pid" 2>/dev/null || true
        for ((i = 0; i < 100; i++)); do
            alive "$1" "$2" || break
            sleep 0.1
        done
        if alive "$1" "$2"; then kill -9 "$pid" 2>/dev/null || true; fi
    fi
    rm -f "$1"
}

# Everything this script cannot fix itself: report it with exit 2 so that a test can skip.
require() {
    [ "$(id -u)" = 0 ] || cannot_run "needs root (slurmd runs jobs as root here and munged is started as a system daemon); running as $(id -un)"
    local c missing=()
    for c in sbatch sinfo squeue scancel scontrol slurmctld slurmd munged munge unmunge; do
        command -v "$c" >/dev/null || missing+=("$c")
    done
    [ ${#missing[@]} -eq 0 ] \
        || cannot_run "missing commands: ${missing[*]} (apt-get install -y slurm-wlm munge)"
}

# free_ports N: N distinct TCP ports in [20000, 32000) that nothing is bound to now
free_ports() {
    if command -v python3 >/dev/null; then
        python3 - "$1" <<'PY'
import random, socket, sys
n, found = int(sys.argv[1]), []
while len(found) < n:
    p = random.randrange(20000, 32000)
    if p in found:
        continue
    s = socket.socket()
    try:
        s.bind(("", p))  # what slurmctld/slurmd will do (they listen on every address)
    except OSError:
        continue
    finally:
        s.close()
    found.append(p)
print(*found)
PY
    else
        # no python: a port is taken as free when nothing accepts a connection to it
        local p found=()
        while [ ${#found[@]} -lt "$1" ]; do
            p=$((20000 + RANDOM % 12000))
            [[ " ${found[*]} " == *" $p "* ]] && continue
            if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then found+=("$p"); fi
        done
        echo "${found[*]}"
    fi
}

# munge authenticates every Slurm message: a key, a running munged, and a round trip that works.
ensure_munge() {
    munge_ok && return 0
    if [ ! -s /etc/munge/munge.key ]; then
        mkdir -p /etc/munge
        dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
        chown munge:munge /etc/munge/munge.key
        chmod 400 /etc/munge/munge.key
    fi
    mkdir -p /run/munge && chown munge:munge /run/munge
    su -s /bin/sh munge -c /usr/sbin/munged 2>"$dir/log/munged.start" \
        || die "munged did not start: $(cat "$dir/log/munged.start"; tail -n 5 /var/log/munge/munged.log)"
    local i
    for ((i = 0; i < 50; i++)); do
        if munge_ok; then
            cat /run/munge/munged.pid >"$munge_marker" # so that stop knows it may stop munged
            return 0
        fi
        sleep 0.1
    done
    die "munged started but 'munge -n | unmunge' fails: $(munge -n 2>&1 | unmunge 2>&1 | head -3)"
}
munge_ok() { munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }

write_conf() {
    local ctld_port=$1 slurmd_port=$2
    # ClusterName: one per DIR, so the state saved in DIR/state always belongs to this DIR's cluster
    local cluster
    cluster=t$(printf %s "$dir" | cksum | cut -d' ' -f1)
    cat >"$conf" <<CONF
# Generated by tools/slurm/one-node.sh for $dir; regenerated at every fresh start.
ClusterName=$cluster
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
MailProg=/bin/true
SchedulerType=sched/backfill
# schedule a submitted batch job at once (the default waits up to 3 s to batch submissions)
SchedulerParameters=batch_sched_delay=0
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
# the node's resources are the ones below, whatever slurmd detects (containers, cgroup limits)
SlurmdParameters=config_overrides
# a node that was down (e.g. slurmd restarted) comes back by itself when it registers
ReturnToService=2
# cancelled jobs: SIGTERM, then SIGKILL 2 s later
KillWait=2
# no accounting database: finished jobs stay visible to 'scontrol show job' for 5 min
MinJobAge=300
InactiveLimit=0
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
}

# Print why start failed with the end of every log, stop what was started (munged too), exit 1.
fail() {
    local log
    {
        echo "$me: $*"
        for log in "$dir"/log/*; do
            [ -s "$log" ] || continue
            echo "--- tail of $log"
            tail -n 25 "$log"
        done
    } >&2
    stop # as the caller would; it may not call stop after a failed start
    exit 1
}

# Wait (until the deadline) for the node to be idle, then run a trivial job through the scheduler:
# only a job that ran proves that controller, node and munge work together.
check_cluster() {
    local deadline=$((SECONDS + timeout_s)) state=
    while :; do
        alive "$dir/slurmctld.pid" slurmctld || fail "slurmctld exited"
        alive "$dir/slurmd.pid" slurmd || fail "slurmd exited"
        state=$(timeout 10 sinfo -h -N -n "$node" -o %T 2>/dev/null) || state=
        # a reused cluster may be busy with the caller's jobs: that is up too
        case $state in idle | mixed | allocated) break ;; esac
        [ $SECONDS -lt "$deadline" ] \
            || fail "node $node not idle after ${timeout_s} s (sinfo says '${state:-no answer}')"
        sleep 0.3
    done
    # The check job: what `sbatch --wait --wrap true` does, but polled every 0.2 s. sbatch --wait
    # polls at growing intervals (2 s, then longer), which made start take ~10 s instead of ~3.5 s.
    local job
    job=$(sbatch --parsable --job-name=one-node-check --output=/dev/null --chdir="$dir" \
        --wrap true 2>"$dir/log/check-job.err") \
        || fail "sbatch of the check job failed: $(cat "$dir/log/check-job.err")"
    while :; do
        state=$(timeout 10 scontrol show job -o "$job" 2>/dev/null | grep -o 'JobState=[A-Z_]*') \
            || state=
        case ${state#JobState=} in
            COMPLETED) return 0 ;;
            PENDING | CONFIGURING | RUNNING | COMPLETING | '') ;;
            *) fail "the check job $job ended as ${state#JobState=}: $(scontrol show job -o "$job" 2>&1)" ;;
        esac
        [ $SECONDS -lt "$deadline" ] \
            || fail "the check job $job ('sbatch --wrap true') not done after ${timeout_s} s (${state:-no answer})"
        sleep 0.2
    done
}

stop_daemons() {
    if alive "$dir/slurmctld.pid" slurmctld && [ -f "$conf" ]; then
        # cancel this cluster's jobs first, so that no slurmstepd or job outlives slurmd
        local jobs deadline=$((SECONDS + 10))
        mapfile -t jobs < <(timeout 10 squeue -h -o %i 2>/dev/null)
        [ ${#jobs[@]} -eq 0 ] || timeout 10 scancel --quiet "${jobs[@]}" 2>/dev/null || true
        while [ $SECONDS -lt $deadline ] && [ -n "$(timeout 5 squeue -h -o %i 2>/dev/null)" ]; do
            sleep 0.2
        done
    fi
    stop_pid "$dir/slurmd.pid" slurmd
    stop_pid "$dir/slurmctld.pid" slurmctld
    # Safety net: a job step that scancel could not end (slurmctld already dead) outlives slurmd.
    # slurmstepd runs with its cwd in DIR/log, which tells this cluster's steps from others'.
    command -v ps >/dev/null || return 0
    local pid comm
    while read -r pid comm; do
        [ "$comm" = slurmstepd ] && [ "$(readlink "/proc/$pid/cwd" 2>/dev/null)" = "$dir/log" ] \
            && kill_tree "$pid"
    done < <(ps -eo pid=,comm=)
    return 0
}

# kill_tree PID: SIGKILL PID and all its descendants
kill_tree() {
    local child
    for child in $(ps -o pid= --ppid "$1"); do kill_tree "$child"; done
    kill -9 "$1" 2>/dev/null || true
}

# launch NAME: start the daemon NAME for DIR and wait until its pid file names it. The command
# returns as soon as it has forked; the daemon writes its pid file a moment later.
launch() {
    "$1" -f "$conf" >>"$dir/log/daemons.start" 2>&1 || fail "$1 did not start"
    local i
    for ((i = 0; i < 100; i++)); do
        alive "$dir/$1.pid" "$1" && return 0
        sleep 0.1
    done
    fail "$1 did not stay up (no live pid in $dir/$1.pid)"
}

start() {
    mkdir -p "$dir/state" "$dir/spool" "$dir/log"
    ensure_munge
    if alive "$dir/slurmctld.pid" slurmctld && alive "$dir/slurmd.pid" slurmd && [ -f "$conf" ]; then
        : # already started for this DIR: reuse, only re-check below
    else
        stop_daemons # half of a cluster (one daemon died): start both afresh
        local ports
        read -r -a ports <<<"$(free_ports 2)"
        write_conf "${ports[0]}" "${ports[1]}"
        : >"$dir/log/daemons.start"
        launch slurmctld
        launch slurmd
    fi
    printf 'export SLURM_CONF=%q\n' "$conf" >"$dir/env"
    check_cluster
}

stop() {
    [ -d "$dir" ] || return 0
    stop_daemons
    # munged: only if one of our starts launched it, and nothing of Slurm is left that needs it
    if [ -f "$munge_marker" ] && ! any_running slurmctld slurmd; then
        stop_pid "$munge_marker" munged
    fi
}

[ $# -eq 2 ] || usage
case $1 in start | stop) ;; *) usage ;; esac
if [ "$1" = start ]; then
    require # before anything is created: exit 2 leaves no trace
    mkdir -p "$2" || die "cannot create $2"
fi
if [ -d "$2" ]; then dir=$(cd "$2" && pwd -P); else dir=$2; fi # absolute: it goes into slurm.conf
# slurm.conf has no quoting: a path with blanks would be cut at the first one
[[ "$dir" != *[[:space:]]* ]] || die "DIR must not contain blanks: '$dir'"
conf=$dir/slurm.conf
export SLURM_CONF=$conf # every Slurm command below talks to this DIR's cluster
node=$(hostname -s)
"$1"
