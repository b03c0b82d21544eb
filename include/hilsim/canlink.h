/* CAN as a command source and reply sink of the HIL session, through a
 * DBC matrix and its map (hilsim/canmap.h), and the same map from the
 * ECU's side.
 *
 * How the cycle meets CAN: commands are taken as they arrive (each cycle
 * reads what waits, at most its frame budget, and applies the newest
 * valid command); the frames hilsim sends go out at their own periods, in
 * plant time: frame k is sent in each cycle that reached a new multiple of
 * round(period_k / dt) steps (late steps made in one cycle skip no frame;
 * the first reply sends every frame; the periods a late cycle passed
 * advance the frame's alive counter as well, so the receiver counts them
 * as lost and counter steps x period is plant time). In lockstep, each command gives one
 * step and the frames due at it.
 *
 * Received frames that are not the command frame (unknown id), have
 * another length than the DBC's, are remote requests or fail E2E are
 * counted by reason and never applied. A command's duties are the DBC's
 * physical values, clamped by the plant like any duty.
 */
#ifndef HILSIM_CANLINK_H
#define HILSIM_CANLINK_H

#include "hilsim/canmap.h"
#include "hilsim/endpoint.h"
#include "hilsim/hil.h"
#include "hilsim/socketcan.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_can_link_counts {
	uint64_t commands;   /* valid commands taken */
	uint64_t unknown_id; /* frames of another id (the session's own echo excluded) */
	uint64_t bad_dlc, rtr, fd_mismatch;
	uint64_t e2e_crc, e2e_repeated, e2e_lost; /* as hs_can_rx_state */
	uint64_t frames_sent, saturated;
	/* what the CAN faults did (hs_can_link_set_faults) */
	uint64_t fault_dropped, fault_delayed, fault_corrupted, fault_stuck, bus_off_suppressed;
	hs_can_bus_counts bus;
} hs_can_link_counts;

typedef struct hs_can_link hs_can_link; /* opaque */

/* On HS_OK the link owns bus. map is borrowed and must outlive it. dt_s is
 * the session's step. Init time. */
HS_API hs_status hs_can_link_new(hs_can_bus *bus, const hs_can_map *map, double dt_s,
				 hs_can_link **out, hs_err *err);
HS_API void hs_can_link_free(hs_can_link *l);
/* Borrowed tables for hs_hil_new_io; l must outlive the session. */
HS_API hs_cmd_source hs_can_link_source(hs_can_link *l);
HS_API hs_reply_sink hs_can_link_sink(hs_can_link *l);
/* Any thread. */
HS_API void hs_can_link_counts_get(const hs_can_link *l, hs_can_link_counts *out);
/* Faults act on the frames hilsim sends: a scenario's can_frame_drop,
 * can_frame_delay, e2e_counter_stuck, e2e_crc_corrupt, can_bus_off (see
 * hilsim test --list). f is copied; its ctx must outlive the session.
 * Init time. */
HS_API void hs_can_link_set_faults(hs_can_link *l, const hs_frame_faults *f);

/* Adds can:IFACE to the core's endpoint kinds (hilsim/endpoint.h), so
 * hs_endpoint_open and scenarios open it. Once, before the first open. */
HS_API hs_status hs_can_register(void);

/* The CAN endpoint (hilsim/endpoint.h) on a bus the caller opened (a
 * wrapped socket, hs_can_bus_wrap_fd), as hs_endpoint_open("can:IFACE")
 * makes it on SocketCAN; name stands for the interface in notes and
 * errors. bus is consumed: the endpoint's on HS_OK, closed on an error.
 * Init time. */
HS_API hs_status hs_can_endpoint_on(hs_can_bus *bus, const char *name, const hs_endpoint_opts *opts,
				    hs_endpoint **out, hs_err *err);

/* ---- the ECU's side of the same map ---- */

/* The command frame for duties duty[0 .. m->n_axes), E2E sealed. RT-safe. */
HS_API void hs_can_ecu_command(const hs_can_map *m, const double *duty, hs_can_tx_state *st,
			       hs_can_frame *out);
/* Takes a frame hilsim sent into r (counts, telemetry, status, per the
 * map; E2E checked with rx[k] for frame k). Returns the frame's index in
 * m->tx, or -1 (another id, or it failed E2E: counted in rx). RT-safe. */
HS_API int hs_can_ecu_take(const hs_can_map *m, const hs_can_frame *f, hs_can_rx_state *rx,
			   hs_reply *r);

#ifdef __cplusplus
}
#endif
#endif
