/* The core's endpoint kinds, each in its own file of this folder, for the
 * table in hs_endpoint.c (the parts' kinds register themselves). */
#ifndef HS_ENDPOINT_KINDS_H
#define HS_ENDPOINT_KINDS_H

#include "hilsim/endpoint.h"

typedef hs_endpoint_spec_kind hs_ep_kind;

extern const hs_ep_kind hs_ep_udp_kind;    /* hs_ep_wire.c */
extern const hs_ep_kind hs_ep_serial_kind; /* hs_ep_wire.c */
extern const hs_ep_kind hs_ep_null_kind;   /* hs_ep_null.c */

#endif
