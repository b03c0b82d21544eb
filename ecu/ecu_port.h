/* hilsim-ecu's side of its link, one file per kind behind one table: the
 * wire on UDP or serial (ecu_port_wire.c) and CAN through the map's signals
 * (ecu_port_can.c). The control loop in hilsim_ecu.c is the same for both:
 * wait for this cycle's reply, take it, compute, send. */
#ifndef HS_ECU_PORT_H
#define HS_ECU_PORT_H

#include <signal.h>
#include <stdbool.h>
#include <stdint.h>
#include <time.h>

#include "../src/util/hs_clock.h"
#include "hilsim/ctl.h"
#include "hilsim/proto.h"

typedef struct ecu_opts {
	const char *link, *setpoint, *setpoint_file, *log, *reply_log, *dbc, *map;
	unsigned e2e_limit, rx_timeout_ms;
	double period_s, duration_s;
	hs_ctl_cfg ctl; /* the controller flags (hs_ctl_set_flag), period_s set after parsing */
	bool cpr_given, bits_given, axes_given, bipolar_given, no_hello;
	bool lockstep, quiet, single, no_phase_align;
	int timeout_ms, priority;
} ecu_opts;

/* Set by SIGINT and SIGTERM: every wait returns. */
extern volatile sig_atomic_t ecu_stop;

typedef struct ecu_port {
	/* Lockstep: the command that goes out before any reply. */
	void (*first)(void *ctx, const double *duty);
	/* Cycle k's replies, the newest into *r (untouched when none came):
	 * paced, until the deadline *next (which the port may move: the wire's
	 * phase alignment); lockstep, for the reply. 1: fresh, 0: none, -1:
	 * stop (said). */
	int (*wait)(void *ctx, uint64_t k, struct timespec *next, hs_reply *r);
	/* Whether the link's own supervision holds the safe state (duty 0)
	 * from cycle k at time t on; NULL: it has none. */
	bool (*safe)(void *ctx, uint64_t k, double t);
	void (*send)(void *ctx, const double *duty, uint64_t k);
	/* After the loop: the last answer taken (lockstep), the counts said
	 * unless quiet. Returns the replies taken (0: the link failed). */
	uint64_t (*finish)(void *ctx);
	void (*close)(void *ctx);
	void *ctx;
} ecu_port;

/* A kind: the links it takes, and its open, which checks the options the
 * kind needs or refuses (by name), then opens it for o (taking what
 * hilsim's INFO says into o->ctl where the kind has one); false: said, and
 * nothing is held. */
typedef struct ecu_port_kind {
	bool (*takes)(const char *link);
	bool (*open)(ecu_opts *o, ecu_port *p);
} ecu_port_kind;

extern const ecu_port_kind ecu_port_can;  /* can:IFACE */
extern const ecu_port_kind ecu_port_wire; /* the rest: udp:, serial: (its own errors) */

#endif
