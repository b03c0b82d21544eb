/* The small interface each transport implements (one .c per transport). */
#ifndef HS_TRANSPORT_IMPL_H
#define HS_TRANSPORT_IMPL_H

#include <netinet/in.h>

#include "hilsim/cobs.h"
#include "hilsim/proto.h"
#include "hilsim/transport.h"

typedef struct hs_transport_vt {
	ssize_t (*recv)(hs_transport *t, uint8_t *buf, size_t cap, hs_peer *from, bool *bad);
	bool (*send)(hs_transport *t, const uint8_t *buf, size_t len, const hs_peer *to);
	void (*close)(hs_transport *t);
} hs_transport_vt;

struct hs_transport {
	const hs_transport_vt *vt;
	hs_transport_kind kind;
	int fd;
	struct sockaddr_in server; /* udp client: where to send */
	/* serial: bytes received so far of the frame being assembled */
	uint8_t rx[2048];
	size_t rx_len;
	bool rx_overflow;
	/* serial: the unsent tail of a frame a short write left behind; it
	 * goes out before anything else, so no frame is ever cut */
	uint8_t tx[HS_COBS_MAX(HS_PROTO_MAX_FRAME) + 1];
	size_t tx_len, tx_off;
	uint32_t kernel_drops; /* udp: SO_RXQ_OVFL, cumulative */
};

/* hs_ipv4 to and from the socket API's form. */
static inline struct sockaddr_in hs_sockaddr_of(hs_ipv4 a)
{
	return (struct sockaddr_in){
	    .sin_family = AF_INET, .sin_port = a.port_be, .sin_addr.s_addr = a.addr_be};
}

static inline hs_ipv4 hs_ipv4_of(const struct sockaddr_in *a)
{
	return (hs_ipv4){.addr_be = a->sin_addr.s_addr, .port_be = a->sin_port};
}

hs_status hs_udp_open(const hs_link_spec *s, bool server, hs_transport **out, hs_err *err);
hs_status hs_serial_open(const hs_link_spec *s, hs_transport **out, hs_err *err);
hs_status hs_serial_wrap_fd(int fd, unsigned baud, bool raw, hs_transport **out, hs_err *err);

#endif
