/* The endpoint kinds, each in its own file of this folder, for the one
 * table in hs_endpoint.c. */
#ifndef HS_ENDPOINT_KINDS_H
#define HS_ENDPOINT_KINDS_H

#include "hilsim/endpoint.h"

typedef hs_status (*hs_ep_open_fn)(const char *spec, const hs_endpoint_opts *opts,
				   hs_endpoint **out, hs_err *err);

/* A kind: the specs it opens and how. */
typedef struct hs_ep_kind {
	const char *prefix; /* "udp:" (ends in ':': a prefix) or "null" (the whole spec) */
	hs_ep_open_fn open;
	const char *usage; /* its spec's form, for the error that lists the kinds */
} hs_ep_kind;

extern const hs_ep_kind hs_ep_udp_kind;    /* hs_ep_wire.c */
extern const hs_ep_kind hs_ep_serial_kind; /* hs_ep_wire.c */
extern const hs_ep_kind hs_ep_can_kind;    /* hs_ep_can.c */
extern const hs_ep_kind hs_ep_null_kind;   /* hs_ep_null.c */

/* A note or warning to the opener, if it asked for them. */
void hs_ep_note(const hs_endpoint_opts *o, bool warning, const char *msg);

#endif
