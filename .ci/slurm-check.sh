#!/usr/bin/env bash
# CI: `reproduce --quick` as a Slurm job array of 4 shards with a dependent merge
# (scripts/slurm/reproduce.sbatch), on a single-node Slurm started here, checked byte for byte
# against a one-machine run. Starts munged, slurmctld and slurmd, and stops exactly those
# processes (by their pid files) at the end, success or failure. Needs root (apt, daemons) and
# the release binary that the test run built.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CARGO_TARGET_DIR:-$PWD/target}/release/mtlrp
[[ -x $BIN ]] || { echo "no release binary at $BIN: run the tests (cargo test --release) first"; exit 1; }
started=$SECONDS

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi
W=$(mktemp -d /tmp/mtlrp-slurm.XXXXXX)
chmod 755 "$W"
mkdir -p "$W/state" "$W/spool" "$W/work" /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
[[ -s /etc/munge/munge.key ]] || { mungekey --create --force && chown munge:munge /etc/munge/munge.key; }

# One node: what slurmd detects of this machine.
node=$(slurmd -C | head -n 1)
host=$(hostname -s)
export SLURM_CONF=$W/slurm.conf
cat >"$SLURM_CONF" <<CONF
ClusterName=mtlrp-ci
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/slurmctld.log
SlurmdLogFile=$W/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
$node State=UNKNOWN
PartitionName=ci Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

stop() {
    local status=$?
    for pidfile in "$W/slurmd.pid" "$W/slurmctld.pid" /run/munge/munged.pid; do
        [[ -s $pidfile ]] || continue
        local pid
        pid=$(cat "$pidfile")
        kill "$pid" 2>/dev/null || continue
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    done
    if [[ $status -ne 0 ]]; then
        echo "slurm check failed; the logs:"
        for log in "$W"/*.log "$W"/work/slurm-*.out /var/log/munge/munged.log; do
            [[ -f $log ]] && { echo "== $log"; tail -n 40 "$log"; }
        done
    else
        rm -rf "$W"
    fi
    exit "$status"
}
trap stop EXIT

runuser -u munge -- munged
slurmctld
slurmd
for _ in $(seq 60); do
    sinfo -h -o %T 2>/dev/null | grep -qx idle && break
    sleep 1
done
sinfo -h -o %T | grep -qx idle || { echo "the Slurm node did not come up"; sinfo || true; exit 1; }
echo "slurm up after $((SECONDS - started)) s: $(sinfo -h -o '%P %D %C %T')"

# The array of shards and its merge, submitted as the README says.
cd "$W/work"
submitted=$(MTLRP=$BIN SHARDS=4 bash "$OLDPWD/scripts/slurm/reproduce.sbatch" "$W/work/sharded" --quick)
echo "$submitted"
merge=$(grep -o 'merge as job [0-9]*' <<<"$submitted" | grep -o '[0-9]*$')
state=""
for _ in $(seq 900); do
    state=$(scontrol show job "$merge" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2 || true)
    [[ $state == COMPLETED || $state == FAILED || $state == CANCELLED || $state == TIMEOUT ]] && break
    sleep 2
done
[[ $state == COMPLETED ]] || { echo "merge job $merge: ${state:-gone}"; exit 1; }
echo "array and merge done after $((SECONDS - started)) s"
cd "$OLDPWD"

# The one-machine run, and the comparison: every result file and figure byte for byte (not the
# seconds of timings.csv and the profiles), the report but for its line of wall time and output folder.
"$BIN" reproduce --quick --out "$W/one" >/dev/null 2>&1
compared=0
while IFS= read -r file; do
    case $file in
    report.md) cmp <(grep -v '^Wall time: ' "$W/one/$file") <(grep -v '^Wall time: ' "$W/work/sharded/$file") ;;
    *) cmp "$W/one/$file" "$W/work/sharded/$file" ;;
    esac
    compared=$((compared + 1))
done < <(cd "$W/one" && find . -type f ! -path '*/jobs/*' ! -name 'timings.csv' ! -name 'profile*.csv' ! -name '.*' | sed 's|^\./||' | sort)
[[ $compared -ge 20 ]] || { echo "only $compared files to compare"; exit 1; }
echo "slurm check passed: $compared files of the sharded reproduce --quick equal the one-machine run's ($((SECONDS - started)) s in all)"
