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

/* Each opens its kind for o (taking what hilsim's INFO says into o->ctl
 * where the kind has one); false: said, and nothing is held. */
bool ecu_port_wire_open(ecu_opts *o, ecu_port *p);
bool ecu_port_can_open(ecu_opts *o, ecu_port *p);

static inline int64_t ecu_mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

#endif
