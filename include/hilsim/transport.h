/* Transports move whole frames; they know nothing of what is in them.
 *
 *   udp      one datagram per frame, non-blocking socket. Binds to
 *            127.0.0.1 unless another address is given. Replies go to a
 *            peer the caller names (the link uses the last valid sender).
 *   serial   a tty in raw mode (termios) at a given baud, frames COBS-
 *            encoded and delimited by 0x00, non-blocking. A write the tty
 *            takes only in part keeps the frame's tail, which goes out first
 *            on the next send or receive: a frame is never cut.
 *
 * Link specs, as on the command line:
 *   udp:PORT | udp:ADDR:PORT            (server: where to bind)
 *   udp:ADDR:PORT                       (client: where the server is)
 *   serial:/dev/ttyX[:BAUD]             (default baud 115200)
 *
 * hs_transport_recv and _send never block: they are the only system calls
 * the real-time thread makes. Open and close are init time.
 */
#ifndef HILSIM_TRANSPORT_H
#define HILSIM_TRANSPORT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h> /* ssize_t */

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hs_transport_kind { HS_TRANSPORT_UDP = 1, HS_TRANSPORT_SERIAL = 2 } hs_transport_kind;

/* An IPv4 address and port, both in network byte order: a sockaddr_in's
 * two fields, without <netinet/in.h> in the API. */
typedef struct hs_ipv4 {
	uint32_t addr_be;
	uint16_t port_be;
} hs_ipv4;

/* A peer address (UDP); unused for serial. */
typedef struct hs_peer {
	hs_ipv4 addr;
	bool valid;
} hs_peer;

typedef struct hs_transport hs_transport; /* opaque */

typedef struct hs_link_spec {
	hs_transport_kind kind;
	hs_ipv4 addr;   /* udp */
	char path[256]; /* serial */
	unsigned baud;  /* serial */
} hs_link_spec;

/* Parses a link spec (see above). "udp:PORT" means 127.0.0.1:PORT on
 * either side; `server` does not change the parse (kept for the callers'
 * clarity). Errors name the spec and what is wrong. */
HS_API hs_status hs_link_spec_parse(const char *spec, bool server, hs_link_spec *out, hs_err *err);

/* Server side: binds (udp) or opens the tty (serial). */
HS_API hs_status hs_transport_open_server(const hs_link_spec *s, hs_transport **out, hs_err *err);
/* Client side: an ephemeral udp socket aimed at the server, or the tty. */
HS_API hs_status hs_transport_open_client(const hs_link_spec *s, hs_transport **out, hs_err *err);
/* Serial on an already open tty fd (the master side of a pty pair, say);
 * the transport takes ownership. */
HS_API hs_status hs_transport_open_serial_fd(int fd, unsigned baud, bool raw, hs_transport **out,
					     hs_err *err);
HS_API void hs_transport_close(hs_transport *t);

/* One frame into buf, or 0 when nothing is waiting; -1 on a hard error;
 * -2 for an empty frame (a zero-length datagram, back-to-back serial
 * delimiters), which the caller counts.
 * *bad_framing is set (and the frame dropped, 0 returned) when a frame
 * exceeds cap or fails COBS decoding (serial). from may be NULL. */
HS_API ssize_t hs_transport_recv(hs_transport *t, uint8_t *buf, size_t cap, hs_peer *from,
				 bool *bad_framing);

/* Sends one frame (to `to` for udp; NULL = the client's server). Returns
 * false if it could not be sent now (full buffer): the frame is dropped. */
HS_API bool hs_transport_send(hs_transport *t, const uint8_t *buf, size_t len, const hs_peer *to);

/* Datagrams the kernel dropped at the socket for want of room (UDP,
 * SO_RXQ_OVFL; 0 where unknown). As of the last receive. */
HS_API uint64_t hs_transport_kernel_drops(const hs_transport *t);

/* The descriptor, for poll(). */
HS_API int hs_transport_fd(const hs_transport *t);
HS_API hs_transport_kind hs_transport_kind_of(const hs_transport *t);
/* The bound local port (udp), for "udp:0". */
HS_API unsigned hs_transport_local_port(const hs_transport *t);

#ifdef __cplusplus
}
#endif
#endif
