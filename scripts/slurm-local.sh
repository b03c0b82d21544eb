#!/bin/sh
# A one-node Slurm cluster on this machine, as root, for hilsim campaign
# --engine slurm and its test: Debian's slurm-wlm and munge.
#   scripts/slurm-local.sh start   then: export SLURM_CONF=$(scripts/slurm-local.sh conf)
#   scripts/slurm-local.sh stop
# It starts nothing when a Slurm cluster already answers (scontrol ping),
# and stop stops only what start started (its state is in $HS_SLURM_DIR,
# default /tmp/hilsim-slurm).
set -eu
dir=${HS_SLURM_DIR:-/tmp/hilsim-slurm}
conf=$dir/slurm.conf
host=$(hostname -s)

case "${1:-}" in
conf)
	echo "$conf"
	;;
start)
	if [ -z "${SLURM_CONF:-}" ] && scontrol ping >/dev/null 2>&1; then
		echo "slurm-local: a Slurm cluster already runs here; starting nothing"
		exit 0
	fi
	if [ "$(id -u)" != 0 ]; then
		echo "slurm-local: needs root (munged and slurmd)" >&2
		exit 1
	fi
	for p in slurmctld slurmd munged sbatch; do
		command -v $p >/dev/null 2>&1 || PATH=$PATH:/usr/sbin
		command -v $p >/dev/null 2>&1 || { echo "slurm-local: $p missing: install slurm-wlm and munge (scripts/install-deps.sh)" >&2; exit 1; }
	done
	mkdir -p "$dir/state" "$dir/spool" /run/munge
	# munge: a key of 1024 random bytes, owned by munge, mode 400
	if [ ! -s /etc/munge/munge.key ]; then
		mkdir -p /etc/munge
		dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 2>/dev/null
		chown munge:munge /etc/munge/munge.key
		chmod 400 /etc/munge/munge.key
		touch "$dir/made-munge-key"
	fi
	chown munge:munge /run/munge
	if ! pgrep -x munged >/dev/null; then
		runuser -u munge -- /usr/sbin/munged
		touch "$dir/started-munged"
	fi
	cpus=$(nproc)
	cat >"$conf" <<CONF
ClusterName=hilsim-local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
	export SLURM_CONF="$conf"
	/usr/sbin/slurmctld -f "$conf"
	/usr/sbin/slurmd -f "$conf"
	touch "$dir/started-slurm"
	for _ in $(seq 1 100); do
		state=$(sinfo -h -o %T 2>/dev/null | head -1)
		case "$state" in
		idle*) echo "slurm-local: node $host idle ($cpus CPUs); export SLURM_CONF=$conf"; exit 0 ;;
		esac
		sleep 0.2
	done
	echo "slurm-local: the node did not come up (state '$state'); see $dir/*.log" >&2
	exit 1
	;;
stop)
	if [ -e "$dir/started-slurm" ]; then
		pids=
		for d in slurmd slurmctld; do
			[ -s "$dir/$d.pid" ] && pids="$pids $(cat "$dir/$d.pid")"
		done
		[ -n "$pids" ] && kill $pids 2>/dev/null || true
		# they save their state as they stop: wait (5 s at most), then remove it
		for _ in $(seq 1 50); do
			alive=
			for p in $pids; do kill -0 "$p" 2>/dev/null && alive=1; done
			[ -n "$alive" ] || break
			sleep 0.1
		done
		rm -f "$dir/started-slurm"
	fi
	if [ -e "$dir/started-munged" ]; then
		pkill -x munged || true
		rm -f "$dir/started-munged"
	fi
	if [ -e "$dir/made-munge-key" ]; then
		rm -f /etc/munge/munge.key "$dir/made-munge-key"
	fi
	rm -rf "$dir"
	;;
*)
	echo "usage: scripts/slurm-local.sh start|stop|conf" >&2
	exit 2
	;;
esac
