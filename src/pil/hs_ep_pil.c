/* Endpoint kind: PIL, the firmware in QEMU (hilsim/pil.h) on the wire
 * endpoint of its link UART's pty, with QEMU as the endpoint's peer. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../util/hs_clock.h"
#include "hilsim/pil.h"

#define HELLO_TIMEOUT_S 10.0

typedef struct pil_peer {
	hs_pil *pil;
	hs_endpoint *ep;
	double t0; /* the first look: the HELLO's time starts then */
	char gone[512];
} pil_peer;

static const char *pil_gone(void *ctx)
{
	pil_peer *p = ctx;
	if (p->gone[0])
		return p->gone;
	double now = hs_mono_s();
	if (p->t0 == 0)
		p->t0 = now;
	int status;
	hs_endpoint_counts c;
	hs_endpoint_counts_get(p->ep, &c);
	const char *why = !hs_pil_alive(p->pil, &status) ? "QEMU exited"
			  : c.infos_sent == 0 && now - p->t0 > HELLO_TIMEOUT_S
			      ? "no HELLO within 10 s"
			      : NULL;
	if (!why)
		return NULL;
	char tail[384];
	hs_pil_console_tail(p->pil, 3, tail, sizeof tail);
	for (char *ch = tail; *ch; ch++)
		if (*ch == '\n')
			*ch = '|';
	snprintf(p->gone, sizeof p->gone, "the firmware: %s (status %d); its console: %s", why,
		 status, tail[0] ? tail : "(nothing)");
	return p->gone;
}

static bool pil_slipped(void *ctx, char *why, size_t cap)
{
	pil_peer *p = ctx;
	hs_pil_wait_end(p->pil, 5.0); /* its summary comes after its last command */
	return hs_pil_console_slipped(hs_pil_console(p->pil), why, cap);
}

static void pil_close(void *ctx)
{
	pil_peer *p = ctx;
	hs_pil_stop(p->pil);
	free(p);
}

static const hs_peer_ops pil_peer_ops = {
    .gone = pil_gone, .close = pil_close, .slipped = pil_slipped};

hs_status hs_pil_endpoint_open(const hs_pil_cfg *cfg, const hs_endpoint_opts *opts,
			       hs_endpoint **out, hs_pil **pil, hs_err *err)
{
	*out = NULL;
	pil_peer *p = calloc(1, sizeof *p);
	if (!p)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	hs_status st = hs_pil_start(cfg, &p->pil, err);
	if (st) {
		free(p);
		return st;
	}
	char spec[128];
	snprintf(spec, sizeof spec, "serial:%s:%u", hs_pil_pty(p->pil), HS_PIL_BAUD);
	if ((st = hs_endpoint_open(spec, opts, &p->ep, err))) {
		pil_close(p);
		return st;
	}
	hs_endpoint_attach_peer(p->ep, &pil_peer_ops, p);
	*out = p->ep;
	*pil = p->pil;
	return HS_OK;
}
