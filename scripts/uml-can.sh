#!/bin/sh
# Runs a command inside User-Mode Linux, where the kernel has SocketCAN:
# boots Debian's linux.uml with the host's file system as its root (read
# only), loads can, can-raw, can-dev and vcan from the package's modules,
# brings up vcan0 and vcan1, runs CMD in the current folder with a tmpfs as
# TMPDIR, prints its output and exits with its status. About 10 s to boot.
# usage: scripts/uml-can.sh CMD [ARG...]
#   UML_MEM (default 512M). Exit 2: UML could not start or the CAN set-up failed.
set -eu
uml=$(command -v linux.uml 2>/dev/null) || {
	echo "uml-can: linux.uml not found: apt-get install user-mode-linux (scripts/install-deps.sh does)" >&2
	exit 2
}
kdir=$(ls -d /usr/lib/uml/modules/*/kernel 2>/dev/null | head -1)
[ -n "$kdir" ] || {
	echo "uml-can: no CAN modules under /usr/lib/uml/modules (user-mode-linux incomplete?)" >&2
	exit 2
}
[ $# -ge 1 ] || {
	echo "usage: scripts/uml-can.sh CMD [ARG...]" >&2
	exit 2
}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# the command, quoted for the inner shell
cmd=""
for a in "$@"; do
	cmd="$cmd '$(printf '%s' "$a" | sed "s/'/'\\\\''/g")'"
done
cat >"$tmp/init" <<INIT
#!/bin/sh
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/root
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t tmpfs scratch /run
mkdir -p /run/tmp
export TMPDIR=/run/tmp
for m in net/can/can.ko net/can/can-raw.ko drivers/net/can/dev/can-dev.ko drivers/net/can/vcan.ko; do
	insmod "$kdir/\$m" || { echo "UML-CAN-SETUP-FAILED insmod \$m"; halt -f; }
done
for i in vcan0 vcan1; do
	ip link add dev \$i type vcan && ip link set up \$i || { echo "UML-CAN-SETUP-FAILED \$i"; halt -f; }
done
cd '$(pwd)'
echo UML-CAN-START
$cmd
echo "UML-CAN-EXIT=\$?"
halt -f
INIT
chmod +x "$tmp/init"
out="$tmp/out"
# as root, UML (the kernel and the processes in it) at SCHED_FIFO, below
# hilsim's own real-time threads, so that a busy host's other work does not
# starve the kernel the bus runs in (UML_PRIORITY=0: SCHED_OTHER)
rt=
prio=${UML_PRIORITY:-60}
if [ "$prio" -gt 0 ] && [ "$(id -u)" = 0 ] && chrt -f "$prio" true 2>/dev/null; then
	rt="chrt -f $prio"
fi
$rt "$uml" mem="${UML_MEM:-512M}" rootfstype=hostfs rootflags=/ ro init="$tmp/init" quiet loglevel=0 \
	con=null con0=fd:0,fd:1 </dev/null >"$out" 2>&1 || true
tr -d '\r' <"$out" >"$out.txt"
if grep -q UML-CAN-SETUP-FAILED "$out.txt" || ! grep -q UML-CAN-START "$out.txt"; then
	echo "uml-can: UML did not come up with vcan0 (its console follows)" >&2
	tail -30 "$out.txt" >&2
	exit 2
fi
sed -n '/^UML-CAN-START$/,/^UML-CAN-EXIT=/p' "$out.txt" | sed '1d;$d'
rc=$(sed -n 's/^UML-CAN-EXIT=\([0-9]*\)$/\1/p' "$out.txt" | tail -1)
[ -n "$rc" ] || {
	echo "uml-can: the command did not finish (UML stopped first; its console follows)" >&2
	tail -20 "$out.txt" >&2
	exit 2
}
exit "$rc"
