#!/usr/bin/env bash
# Slurm for real: a one-node cluster on this machine (munged, slurmctld and
# slurmd from Debian's slurm-wlm and munge), deploy/slurm/submit.sh's
# set-up job, 3-task array and finalize job against the stand-in, and the
# result compared, file by file, with one unsharded `mapit curate`. The
# daemons are stopped at the end, whatever happens.
#
#   tests/slurm/run.sh MAPIT   (a mapit built with --features fixtures)
# Needs root (the daemons run as root here, with SlurmUser=root).
set -euo pipefail
cd "$(dirname "$0")/../.."
mapit=$(realpath "${1:?usage: tests/slurm/run.sh path/to/mapit}")
work=$(mktemp -d /tmp/mapit-slurm.XXXXXX)
chmod 755 "$work" # munged runs as the munge user
host=$(hostname -s)
pids=()
cleanup() {
  local rc=$?
  scancel --quiet --user=root 2>/dev/null || true
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  [ -f "$work/slurmctld.pid" ] && kill "$(cat "$work/slurmctld.pid")" 2>/dev/null || true
  [ -f "$work/slurmd.pid" ] && kill "$(cat "$work/slurmd.pid")" 2>/dev/null || true
  [ -f "$work/munged.pid" ] && kill "$(cat "$work/munged.pid")" 2>/dev/null || true
  if [ "$rc" != 0 ]; then
    for f in "$work"/*.log; do echo "--- $f"; tail -n 30 "$f"; done >&2
    echo "kept $work" >&2
  else
    rm -rf "$work"
  fi
  exit "$rc"
}
trap cleanup EXIT
# Waits up to $1 seconds for the command after it to succeed.
wait_for() {
  local limit=$1; shift
  local t=$SECONDS
  until "$@" >/dev/null 2>&1; do
    if ((SECONDS - t > limit)); then echo "timed out after ${limit}s: $*" >&2; return 1; fi
    sleep 0.5
  done
}

# munge: the authentication Slurm's daemons and clients share (a key of
# this machine's own, in the work folder).
# The key's folder is the munge user's alone; the socket's must be open.
mkdir -p "$work/munge" "$work/munge-key" "$work/state" "$work/spool"
dd if=/dev/urandom of="$work/munge-key/munge.key" bs=1024 count=1 status=none
chown -R munge:munge "$work/munge" "$work/munge-key"
chmod 755 "$work/munge"
chmod 700 "$work/munge-key"
chmod 400 "$work/munge-key/munge.key"
runuser -u munge -- /usr/sbin/munged --key-file="$work/munge-key/munge.key" \
  --socket="$work/munge/munge.socket" --pid-file="$work/munge/munged.pid" \
  --log-file="$work/munge/munged.log" --seed-file="$work/munge/munged.seed"
cp "$work/munge/munged.pid" "$work/munged.pid"
wait_for 20 munge --socket="$work/munge/munge.socket" -n

cpus=$(nproc)
cat >"$work/slurm.conf" <<CONF
ClusterName=mapit-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MinJobAge=3600
NodeName=$host CPUs=$cpus RealMemory=2000 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
/usr/sbin/slurmctld -i -f "$SLURM_CONF"
/usr/sbin/slurmd -f "$SLURM_CONF"
wait_for 60 bash -c "sinfo -h -o %T | grep -qx idle"
echo "slurm: $(sinfo -h -o '%P %D %T %c')"

# The stand-in, with the recorded sequence copied over several z14 tiles.
"$mapit" fixtures serve --dir tests/fixtures --port 0 --replicas 24 --replica-step-m 120 \
  --curate-config "$work/config.toml" >"$work/standin.log" 2>&1 &
pids+=($!)
wait_for 30 grep -q "curate config in" "$work/standin.log"
printf '[limits]\nconcurrency = 2\n' >>"$work/config.toml"
export MAPILLARY_TOKEN="MLY|4242424242|slurmTestToken0123456789abcdef"

"$mapit" curate --config "$work/config.toml" --out "$work/one" -q | tee "$work/one.requests"

# The job, as a user submits it; its logs go to the work folder.
ids=$(MAPIT="$mapit" MAPIT_ARGS=-q deploy/slurm/submit.sh "$work/config.toml" "$work/sharded" 3 \
  --output="$work/%x-%A_%a.log" --chdir="$work")
read -r setup array final <<<"$ids"
echo "submitted: set-up $setup, array $array (3 tasks), finalize $final"
wait_for 900 bash -c "[ -z \"\$(squeue -h -j $setup,$array,$final 2>/dev/null)\" ]"
state() { scontrol show job "$1" | grep -o 'JobState=[A-Z_]*' | sort -u | tr '\n' ' '; }
for j in "$setup" "$array" "$final"; do
  s=$(state "$j")
  echo "job $j: $s"
  [ "$s" = "JobState=COMPLETED " ] || { echo "job $j did not complete" >&2; exit 1; }
done
test -f "$work/sharded/shards/0-of-3.json" && test -f "$work/sharded/shards/2-of-3.json"
# Three array tasks ran, each its own shard.
for k in 0 1 2; do grep -q "shard $k/3" "$work"/mapit-shard-"${array}"_*.log; done
# Shards + finalize hold the unsharded run's dataset, byte for byte.
diff -r --exclude=shards "$work/one" "$work/sharded"
echo "unsharded: $(cat "$work/one.requests")"
echo "sharded:   $(grep -h '^job:' "$work"/mapit-finalize-*.log)"
echo "slurm test: the 3-shard job equals one run"
rm -rf "$work/one" "$work/sharded"
