/* A raw SocketCAN socket on one interface: classic CAN and CAN FD, 11- and
 * 29-bit ids, non-blocking, kernel receive timestamps, error frames
 * counted by class. Bitrate and the interface's set-up stay with `ip link`
 * (or libsocketcan); opening checks the interface exists and is up and
 * says what to run when it is not.
 *
 * hs_can_bus_recv and hs_can_bus_send make one system call each and never
 * block: RT-safe in the sense of the link's own transports. A full
 * transmit queue (ENOBUFS) counts the frame as dropped.
 */
#ifndef HILSIM_SOCKETCAN_H
#define HILSIM_SOCKETCAN_H

#include <stdbool.h>
#include <stdint.h>

#include "hilsim/dbc.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_can_frame {
	uint32_t id;   /* 11 or 29 bits */
	bool extended; /* 29-bit id */
	bool fd;       /* a CAN FD frame */
	bool brs;      /* CAN FD: the data phase at the data bit rate (CANFD_BRS) */
	bool rtr;      /* a remote request (classic only) */
	uint8_t len;   /* data bytes: 0..8, FD 0..64 */
	uint8_t data[HS_CAN_MAX_DATA];
	int64_t t_ns; /* kernel receive time (CLOCK_REALTIME), 0 if none */
} hs_can_frame;

typedef struct hs_can_bus_counts {
	uint64_t rx, tx;
	uint64_t tx_dropped;   /* ENOBUFS: the queue was full */
	uint64_t tx_failed;    /* other send errors */
	uint64_t error_frames; /* every error frame ... */
	uint64_t bus_off;      /* ... by class */
	uint64_t error_passive;
	uint64_t lost_arbitration;
	uint64_t controller;  /* controller problems other than error-passive */
	uint64_t rx_overflow; /* SO_RXQ_OVFL: frames the kernel dropped at the socket */
} hs_can_bus_counts;

typedef struct hs_can_bus hs_can_bus; /* opaque */

/* A link spec's CAN interface: "can:vcan0" gives "vcan0" (a pointer into
 * link), any other spec NULL. The one place a "can:" spec is read (the
 * CAN endpoint, src/endpoint/hs_ep_can.c). */
HS_API const char *hs_can_link_iface(const char *link);

/* Opens IFACE (fd: accept and send CAN FD frames). Errors name the
 * interface and what to run ("ip link set up vcan0"); a kernel without
 * SocketCAN is named as such. Init time. */
HS_API hs_status hs_can_bus_open(const char *iface, bool fd, hs_can_bus **out, hs_err *err);
/* A bus on a socket of the caller's that carries one struct can_frame or
 * canfd_frame per packet, as a raw CAN socket does (a SOCK_SEQPACKET
 * socketpair in the tests, with the test as the rest of the bus). The
 * bus owns fd; it should be non-blocking. Init time. */
HS_API hs_status hs_can_bus_wrap_fd(int fd, bool fd_frames, hs_can_bus **out, hs_err *err);
HS_API void hs_can_bus_close(hs_can_bus *b);
/* 1: a data or remote frame in *f; 0: nothing waiting (error frames are
 * counted and skipped); -1: the socket failed. */
HS_API int hs_can_bus_recv(hs_can_bus *b, hs_can_frame *f);
/* False when the frame was not queued (counted: dropped or failed). */
HS_API bool hs_can_bus_send(hs_can_bus *b, const hs_can_frame *f);
HS_API int hs_can_bus_fd(const hs_can_bus *b);
HS_API void hs_can_bus_counts_get(const hs_can_bus *b, hs_can_bus_counts *out);

#ifdef __cplusplus
}
#endif
#endif
