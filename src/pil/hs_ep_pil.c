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

/* The firmware's own account, from its console's summary line ("hilsim-fw:
 * done: P periods, O overruns, T ticks missed, R replies, B bad frames, L
 * bytes lost, S stale replies; ..."). In QEMU the firmware's clock is the
 * host's: an overrun or a missed tick of its microseconds-long step is the
 * emulator running late, the host's time, not the firmware's; so are stale
 * replies beyond 1 % of its periods (QEMU's UART, a host thread, late:
 * quiet runs here have none or one). */
static bool pil_slipped(void *ctx, char *why, size_t cap)
{
	pil_peer *p = ctx;
	hs_pil_wait_end(p->pil, 5.0); /* its summary comes after its last command */
	FILE *f = fopen(hs_pil_console(p->pil), "r");
	if (!f)
		return false;
	char line[512];
	unsigned long per = 0, over = 0, missed = 0, stale = 0, p50 = 0, p99 = 0, max = 0;
	bool found = false, rtt = false;
	while (fgets(line, sizeof line, f)) {
		const char *d = strstr(line, "hilsim-fw: done: ");
		const char *t = strstr(line, "hilsim-fw: reply round trip");
		found |=
		    d && sscanf(d,
				"hilsim-fw: done: %lu periods, %lu overruns, %lu ticks missed, "
				"%*u replies, %*u bad frames, %*u bytes lost, %lu stale replies",
				&per, &over, &missed, &stale) == 4;
		t = t ? strstr(t, " p50 ") : NULL;
		rtt |= t && sscanf(t, " p50 %lu p99 %lu max %lu", &p50, &p99, &max) == 3;
	}
	fclose(f);
	if (!found)
		return false;
	int n =
	    snprintf(why, cap,
		     "the firmware counted %lu overruns and %lu ticks missed in %lu periods (%lu "
		     "stale replies)",
		     over, missed, per, stale);
	if (rtt && n > 0 && (size_t)n < cap)
		n += snprintf(why + n, cap - (size_t)n,
			      "; its reply round trip p50 %lu us, p99 %lu us, max %lu us", p50, p99,
			      max);
	hs_pil_profile prof;
	if (n > 0 && (size_t)n < cap && hs_pil_profile_read(hs_pil_console(p->pil), &prof)) {
		char text[512];
		hs_pil_profile_text(&prof, text, sizeof text);
		snprintf(why + n, cap - (size_t)n, "; its %s", text);
	}
	return over > 0 || missed > 0 || stale * 100 > per;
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
