#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, to run the workflow through
# workflow/profiles/slurm (see workflow/profiles/slurm-local) without a cluster.
#
#   workflow/profiles/slurm/local-cluster.sh start    # install (apt) if needed, start, wait until the node is idle
#   workflow/profiles/slurm/local-cluster.sh status   # daemons, partition and node; non-zero when not usable
#   workflow/profiles/slurm/local-cluster.sh stop     # stop the daemons this script started
#
# Needs root and Debian/Ubuntu (apt). Starts munged, slurmctld and slurmd
# directly (no systemd), one node with this machine's CPUs and its memory less
# a margin, one partition "local" (Default=YES, no time limit). No cgroups
# (proctrack/linuxproc, task/none) and no accounting database: status is read
# with squeue, so MinJobAge keeps finished jobs visible for 10 minutes (the
# slurm-local profile sets slurm-status-command: squeue and slurm-no-account).
# Every step is idempotent; start exits non-zero, with the reason and the
# daemon's log, when Slurm cannot start.
set -euo pipefail

PARTITION=${CPD_SLURM_PARTITION:-local}
CONF_DIR=/etc/slurm
CONF=$CONF_DIR/slurm.conf
MARKER="# Written by cpd workflow/profiles/slurm/local-cluster.sh"
LOG_DIR=/var/log/slurm
STATE_DIR=/var/lib/slurm
CTLD_PID=/run/slurmctld.pid
SLURMD_PID=/run/slurmd.pid
MUNGE_PID=/run/munge/munged.pid
PACKAGES=(munge slurmctld slurmd slurm-client)
START_TIMEOUT=${CPD_SLURM_START_TIMEOUT:-60}

die() {
    echo "local-cluster: $*" >&2
    exit 1
}
say() { echo "local-cluster: $*"; }

alive() { # pid file -> is its process running
    [[ -s $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null
}

log_tail() {
    local f
    for f in "$@"; do
        [[ -s $f ]] && { echo "---- last lines of $f" >&2; tail -n 15 "$f" >&2; }
    done
    return 0
}

install_packages() {
    local missing=() p
    for p in "${PACKAGES[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    ((${#missing[@]} == 0)) && return 0
    command -v apt-get >/dev/null || die "Slurm is not installed and there is no apt-get to install ${missing[*]}"
    say "installing ${missing[*]} (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    if ! { apt-get install -y -qq "${missing[@]}" || { apt-get update -qq && apt-get install -y -qq "${missing[@]}"; }; } >/tmp/cpd-local-slurm-apt.log 2>&1; then
        tail -n 20 /tmp/cpd-local-slurm-apt.log >&2
        die "apt-get could not install ${missing[*]} (log: /tmp/cpd-local-slurm-apt.log)"
    fi
}

node_line() {
    # The node as slurmd detects it (CPUs, sockets, cores, threads), memory less a margin:
    # 10% of MemTotal, at least 1 GiB, for the OS and the daemons.
    local detected mem_mb margin
    mem_mb=$(($(awk '/^MemTotal:/ {print $2}' /proc/meminfo) / 1024))
    margin=$((mem_mb / 10 > 1024 ? mem_mb / 10 : 1024))
    detected=$(slurmd -C 2>/dev/null | head -n 1 | grep '^NodeName=' || true)
    if [[ -n $detected ]]; then
        detected=$(sed -E 's/^NodeName=[^ ]+ //; s/ ?RealMemory=[0-9]+//' <<<"$detected")
    else
        detected="CPUs=$(nproc)"
    fi
    echo "NodeName=$NODE NodeAddr=127.0.0.1 $detected RealMemory=$((mem_mb - margin)) State=UNKNOWN"
}

write_config() {
    if [[ -e $CONF ]] && ! grep -qF "$MARKER" "$CONF"; then
        die "$CONF exists and was not written by this script; not replacing a real cluster's configuration"
    fi
    mkdir -p "$CONF_DIR" "$LOG_DIR" "$STATE_DIR/slurmctld" "$STATE_DIR/slurmd"
    chown slurm:slurm "$LOG_DIR" "$STATE_DIR/slurmctld"
    local new
    new=$(
        cat <<EOF
$MARKER
# (single-node test cluster; rewritten by every start)
ClusterName=cpd-local
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=slurm
SlurmctldPort=6817
SlurmdPort=6818
AuthType=auth/munge
StateSaveLocation=$STATE_DIR/slurmctld
SlurmdSpoolDir=$STATE_DIR/slurmd
SlurmctldPidFile=$CTLD_PID
SlurmdPidFile=$SLURMD_PID
SlurmctldLogFile=$LOG_DIR/slurmctld.log
SlurmdLogFile=$LOG_DIR/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# No cgroups in containers: track processes through /proc, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
# No accounting database: status comes from squeue, which shows a finished job
# for MinJobAge seconds (the executor needs >= 3 x its status-check interval).
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MinJobAge=600
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
ReturnToService=2
JobRequeue=1
KillWait=10
MpiDefault=none
$(node_line)
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    )
    if [[ ! -e $CONF ]] || [[ "$(cat "$CONF")" != "$new" ]]; then
        printf '%s\n' "$new" >"$CONF"
        chmod 644 "$CONF"
        return 0 # changed
    fi
    return 1
}

start_munge() {
    alive "$MUNGE_PID" && return 0
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    chmod 0755 /run/munge
    if [[ ! -s /etc/munge/munge.key ]]; then
        if command -v mungekey >/dev/null; then mungekey --create --keyfile=/etc/munge/munge.key; else
            dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
        fi
        chown munge:munge /etc/munge/munge.key
        chmod 0400 /etc/munge/munge.key
    fi
    runuser -u munge -- /usr/sbin/munged --pid-file="$MUNGE_PID" ||
        { log_tail /var/log/munge/munged.log; die "munged did not start"; }
    local i
    for i in $(seq 20); do
        munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && return 0
        sleep 0.5
    done
    log_tail /var/log/munge/munged.log
    die "munged started but munge -n | unmunge fails"
}

start() {
    [[ $(id -u) == 0 ]] || die "must run as root (installs packages, starts daemons)"
    install_packages
    NODE=$(hostname -s)
    local changed=0
    write_config && changed=1
    start_munge
    if ((changed)) && { alive "$CTLD_PID" || alive "$SLURMD_PID"; }; then
        say "configuration changed: restarting slurmctld and slurmd"
        stop_slurm
    fi
    if ! alive "$CTLD_PID"; then
        # -c: ignore saved state of a previous configuration (node, partition)
        slurmctld -c >/dev/null 2>&1 || true
    fi
    if ! alive "$SLURMD_PID"; then
        slurmd >/dev/null 2>&1 || true
    fi
    local waited=0 state=""
    while ((waited < START_TIMEOUT)); do
        alive "$CTLD_PID" || { sleep 1; alive "$CTLD_PID" || { log_tail "$LOG_DIR/slurmctld.log"; die "slurmctld is not running"; }; }
        alive "$SLURMD_PID" || { sleep 1; alive "$SLURMD_PID" || { log_tail "$LOG_DIR/slurmd.log"; die "slurmd is not running"; }; }
        state=$(sinfo -h -n "$NODE" -o %T 2>/dev/null | head -n 1 || true)
        case $state in
        idle | mixed | allocated | completing) break ;;
        down* | drain* | fail*) scontrol update NodeName="$NODE" State=RESUME >/dev/null 2>&1 || true ;;
        esac
        sleep 1
        waited=$((waited + 1))
    done
    case $state in
    idle | mixed | allocated | completing) ;;
    *)
        log_tail "$LOG_DIR/slurmctld.log" "$LOG_DIR/slurmd.log"
        die "node $NODE is '${state:-unknown}' after ${START_TIMEOUT}s, not usable"
        ;;
    esac
    say "up: partition $PARTITION, node $NODE ($state)"
    sinfo -o "%P %a %l %D %T %c %m %N"
}

stop_daemon() { # name pidfile
    local pid i
    alive "$2" || return 0
    pid=$(cat "$2")
    kill "$pid" 2>/dev/null || true
    for i in $(seq 30); do
        kill -0 "$pid" 2>/dev/null || { rm -f "$2"; return 0; }
        sleep 0.5
    done
    kill -9 "$pid" 2>/dev/null || true
    rm -f "$2"
}

stop_slurm() {
    stop_daemon slurmd "$SLURMD_PID"
    stop_daemon slurmctld "$CTLD_PID"
}

stop() {
    [[ $(id -u) == 0 ]] || die "must run as root"
    if [[ -e $CONF ]] && ! grep -qF "$MARKER" "$CONF"; then
        die "$CONF was not written by this script; not stopping a real cluster's daemons"
    fi
    stop_slurm
    stop_daemon munged "$MUNGE_PID"
    say "stopped"
}

status() {
    local rc=0 name pidfile
    for name in munged:$MUNGE_PID slurmctld:$CTLD_PID slurmd:$SLURMD_PID; do
        pidfile=${name#*:}
        if alive "$pidfile"; then echo "${name%%:*}: running (pid $(cat "$pidfile"))"; else
            echo "${name%%:*}: not running"
            rc=1
        fi
    done
    if command -v sinfo >/dev/null && sinfo -h >/dev/null 2>&1; then
        sinfo -o "%P %a %l %D %T %c %m %N"
        sinfo -h -p "$PARTITION" -o %T | grep -qE '^(idle|mixed|allocated|completing)' || rc=1
    else
        echo "sinfo: no answer from slurmctld"
        rc=1
    fi
    return $rc
}

case ${1:-} in
start) start ;;
stop) stop ;;
status) status ;;
*)
    echo "usage: $0 start|stop|status" >&2
    exit 2
    ;;
esac
