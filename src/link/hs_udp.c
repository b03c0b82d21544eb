/* UDP transport: one datagram is one frame; non-blocking both ways. */
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "hs_transport_impl.h"

static ssize_t udp_recv(hs_transport *t, uint8_t *buf, size_t cap, hs_peer *from, bool *bad)
{
	struct sockaddr_in a;
	struct iovec iov = {.iov_base = buf, .iov_len = cap};
	union {
		char b[CMSG_SPACE(sizeof(uint32_t))];
		struct cmsghdr align;
	} ctl;
	struct msghdr m = {.msg_name = &a,
			   .msg_namelen = sizeof a,
			   .msg_iov = &iov,
			   .msg_iovlen = 1,
			   .msg_control = ctl.b,
			   .msg_controllen = sizeof ctl.b};
	/* MSG_TRUNC: the real length comes back even when it exceeds cap */
	ssize_t n = recvmsg(t->fd, &m, MSG_DONTWAIT | MSG_TRUNC);
	if (n < 0)
		return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? 0 : -1;
	/* SO_RXQ_OVFL: the datagrams the kernel dropped at this socket so far */
	for (struct cmsghdr *c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c))
		if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
			uint32_t drops;
			memcpy(&drops, CMSG_DATA(c), sizeof drops);
			t->kernel_drops = drops;
		}
	if (from) {
		from->addr = hs_ipv4_of(&a);
		from->valid = true;
	}
	if ((size_t)n > cap) {
		*bad = true; /* longer than any valid frame */
		return 0;
	}
	return n == 0 ? -2 : n; /* an empty datagram is a frame too: counted, never silent */
}

static bool udp_send(hs_transport *t, const uint8_t *buf, size_t len, const hs_peer *to)
{
	struct sockaddr_in peer;
	const struct sockaddr_in *a = &t->server;
	if (to) {
		peer = hs_sockaddr_of(to->addr);
		a = &peer;
	}
	ssize_t n = sendto(t->fd, buf, len, MSG_DONTWAIT, (const struct sockaddr *)a, sizeof *a);
	return n == (ssize_t)len;
}

static void udp_close(hs_transport *t)
{
	close(t->fd);
	free(t);
}

static const hs_transport_vt udp_vt = {udp_recv, udp_send, udp_close};

hs_status hs_udp_open(const hs_link_spec *s, bool server, hs_transport **out, hs_err *err)
{
	*out = NULL;
	int fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
	if (fd < 0)
		return hs_fail(err, HS_ERR_IO, "udp: socket: %s", strerror(errno));
	int one = 1;
	if (server) /* best effort: older kernels lack it, then drops read 0 */
		setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
	struct sockaddr_in sa = hs_sockaddr_of(s->addr);
	if (server && bind(fd, (const struct sockaddr *)&sa, sizeof sa) != 0) {
		int e = errno;
		close(fd);
		return hs_fail(err, HS_ERR_IO, "udp: bind to port %u: %s", ntohs(s->addr.port_be),
			       strerror(e));
	}
	hs_transport *t = calloc(1, sizeof *t);
	if (!t) {
		close(fd);
		return hs_fail(err, HS_ERR_NOMEM, "udp: out of memory");
	}
	t->vt = &udp_vt;
	t->kind = HS_TRANSPORT_UDP;
	t->fd = fd;
	if (!server)
		t->server = sa;
	*out = t;
	return HS_OK;
}
