/* Raw SocketCAN (see hilsim/socketcan.h). */
#include <errno.h>
#include <fcntl.h>
#include <net/if.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>

#include "hilsim/socketcan.h"

struct hs_can_bus {
	int fd;
	bool fd_frames;
	char iface[IFNAMSIZ];
	/* written by the socket's one user, read by any thread */
	_Atomic uint64_t rx, tx, tx_dropped, tx_failed, error_frames, bus_off, error_passive,
	    lost_arbitration, controller;
	_Atomic uint32_t rx_overflow;
};

hs_status hs_can_bus_open(const char *iface, bool fd, hs_can_bus **out, hs_err *err)
{
	*out = NULL;
	if (!iface[0] || strlen(iface) >= IFNAMSIZ)
		return hs_fail(err, HS_ERR_INVALID,
			       "CAN interface %s: an interface name of 1..%d characters", iface,
			       IFNAMSIZ - 1);
	int s = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
	if (s < 0)
		return hs_fail(
		    err, HS_ERR_IO, "CAN interface %s: %s%s", iface, strerror(errno),
		    errno == EAFNOSUPPORT
			? ": this kernel has no SocketCAN (AF_CAN); load can and can-raw "
			  "(modprobe can-raw), or run inside a kernel that has them "
			  "(scripts/uml-can.sh)"
			: "");
	struct ifreq ifr;
	memset(&ifr, 0, sizeof ifr);
	memcpy(ifr.ifr_name, iface, strlen(iface));
	if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
		close(s);
		return hs_fail(
		    err, HS_ERR_IO,
		    "CAN interface %s: no such interface (a virtual one: ip link add dev %s type "
		    "vcan && ip link set up %s)",
		    iface, iface, iface);
	}
	int index = ifr.ifr_ifindex;
	if (ioctl(s, SIOCGIFFLAGS, &ifr) < 0 || !(ifr.ifr_flags & IFF_UP)) {
		close(s);
		return hs_fail(
		    err, HS_ERR_IO,
		    "CAN interface %s: the interface is down: ip link set %s up (type can: set "
		    "its bitrate first, ip link set %s type can bitrate 500000)",
		    iface, iface, iface);
	}
	int on = 1;
	can_err_mask_t mask = CAN_ERR_MASK;
	if ((fd && setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) < 0) ||
	    setsockopt(s, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) < 0 ||
	    setsockopt(s, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) < 0 ||
	    setsockopt(s, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on) < 0) {
		int e = errno;
		close(s);
		return hs_fail(err, HS_ERR_IO, "CAN interface %s: socket options: %s%s", iface,
			       strerror(e),
			       fd ? " (is the interface CAN FD? ip link set IFACE mtu 72)" : "");
	}
	struct sockaddr_can addr = {.can_family = AF_CAN, .can_ifindex = index};
	if (bind(s, (struct sockaddr *)&addr, sizeof addr) < 0) {
		int e = errno;
		close(s);
		return hs_fail(err, HS_ERR_IO, "CAN interface %s: bind: %s", iface, strerror(e));
	}
	hs_can_bus *b = calloc(1, sizeof *b);
	if (!b) {
		close(s);
		return hs_fail(err, HS_ERR_NOMEM, "CAN: out of memory");
	}
	b->fd = s;
	b->fd_frames = fd;
	memcpy(b->iface, iface, strlen(iface) + 1);
	*out = b;
	return HS_OK;
}

hs_status hs_can_bus_wrap_fd(int fd, bool fd_frames, hs_can_bus **out, hs_err *err)
{
	*out = NULL;
	hs_can_bus *b = calloc(1, sizeof *b);
	if (!b)
		return hs_fail(err, HS_ERR_NOMEM, "CAN: out of memory");
	b->fd = fd;
	b->fd_frames = fd_frames;
	snprintf(b->iface, sizeof b->iface, "fd%d", fd);
	*out = b;
	return HS_OK;
}

void hs_can_bus_close(hs_can_bus *b)
{
	if (!b)
		return;
	close(b->fd);
	free(b);
}

static void count_error(hs_can_bus *b, const struct canfd_frame *f)
{
	atomic_fetch_add_explicit(&b->error_frames, 1, memory_order_relaxed);
	canid_t id = f->can_id;
	if (id & CAN_ERR_BUSOFF)
		atomic_fetch_add_explicit(&b->bus_off, 1, memory_order_relaxed);
	if (id & CAN_ERR_LOSTARB)
		atomic_fetch_add_explicit(&b->lost_arbitration, 1, memory_order_relaxed);
	if (id & CAN_ERR_CRTL) {
		if (f->data[1] & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE))
			atomic_fetch_add_explicit(&b->error_passive, 1, memory_order_relaxed);
		else
			atomic_fetch_add_explicit(&b->controller, 1, memory_order_relaxed);
	}
}

int hs_can_bus_recv(hs_can_bus *b, hs_can_frame *out)
{
	for (;;) {
		struct canfd_frame f;
		char ctrl[CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(uint32_t))];
		struct iovec iov = {.iov_base = &f, .iov_len = sizeof f};
		struct msghdr msg = {.msg_iov = &iov,
				     .msg_iovlen = 1,
				     .msg_control = ctrl,
				     .msg_controllen = sizeof ctrl};
		ssize_t n = recvmsg(b->fd, &msg, MSG_DONTWAIT);
		if (n < 0)
			return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? 0 : -1;
		if (n != CAN_MTU && n != CANFD_MTU)
			continue; /* not a frame the kernel would give: ignore */
		int64_t t_ns = 0;
		for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
			if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
				struct timespec ts;
				memcpy(&ts, CMSG_DATA(c), sizeof ts);
				t_ns = (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
			} else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
				uint32_t d;
				memcpy(&d, CMSG_DATA(c), sizeof d);
				atomic_store_explicit(&b->rx_overflow, d, memory_order_relaxed);
			}
		}
		if (f.can_id & CAN_ERR_FLAG) {
			count_error(b, &f);
			continue;
		}
		atomic_fetch_add_explicit(&b->rx, 1, memory_order_relaxed);
		out->extended = (f.can_id & CAN_EFF_FLAG) != 0;
		out->rtr = (f.can_id & CAN_RTR_FLAG) != 0;
		out->id = f.can_id & (out->extended ? CAN_EFF_MASK : CAN_SFF_MASK);
		out->fd = n == CANFD_MTU;
		out->brs = out->fd && (f.flags & CANFD_BRS);
		out->len = f.len > HS_CAN_MAX_DATA ? HS_CAN_MAX_DATA : f.len;
		if (!out->fd && out->len > 8)
			out->len = 8;
		memcpy(out->data, f.data, out->len);
		out->t_ns = t_ns;
		return 1;
	}
}

bool hs_can_bus_send(hs_can_bus *b, const hs_can_frame *in)
{
	struct canfd_frame f;
	memset(&f, 0, sizeof f);
	f.can_id = in->id | (in->extended ? CAN_EFF_FLAG : 0) | (in->rtr ? CAN_RTR_FLAG : 0);
	f.len = in->len;
	f.flags = in->fd && in->brs ? CANFD_BRS : 0;
	memcpy(f.data, in->data, in->len);
	size_t size = in->fd ? CANFD_MTU : CAN_MTU;
	ssize_t n = write(b->fd, &f, size);
	if (n == (ssize_t)size) {
		atomic_fetch_add_explicit(&b->tx, 1, memory_order_relaxed);
		return true;
	}
	if (n < 0 && (errno == ENOBUFS || errno == EAGAIN))
		atomic_fetch_add_explicit(&b->tx_dropped, 1, memory_order_relaxed);
	else
		atomic_fetch_add_explicit(&b->tx_failed, 1, memory_order_relaxed);
	return false;
}

int hs_can_bus_fd(const hs_can_bus *b)
{
	return b->fd;
}

void hs_can_bus_counts_get(const hs_can_bus *b, hs_can_bus_counts *o)
{
	hs_can_bus *x = (hs_can_bus *)b;
	o->rx = atomic_load(&x->rx);
	o->tx = atomic_load(&x->tx);
	o->tx_dropped = atomic_load(&x->tx_dropped);
	o->tx_failed = atomic_load(&x->tx_failed);
	o->error_frames = atomic_load(&x->error_frames);
	o->bus_off = atomic_load(&x->bus_off);
	o->error_passive = atomic_load(&x->error_passive);
	o->lost_arbitration = atomic_load(&x->lost_arbitration);
	o->controller = atomic_load(&x->controller);
	o->rx_overflow = atomic_load(&x->rx_overflow);
}
