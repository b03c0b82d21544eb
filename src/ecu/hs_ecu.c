/* ECU client: send commands, wait for replies with poll(2). */
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hilsim/ecu.h"

struct hs_ecu {
	hs_transport *t;
	uint32_t seq;
	hs_ecu_counts c;
	uint8_t rx[HS_PROTO_MAX_FRAME];
	uint8_t last[HS_PROTO_MAX_FRAME];
	size_t last_len;
	uint8_t tx[HS_PROTO_MAX_FRAME];
};

hs_status hs_ecu_open_transport(hs_transport *t, hs_ecu **out, hs_err *err)
{
	*out = calloc(1, sizeof **out);
	if (!*out) {
		hs_transport_close(t);
		return hs_fail(err, HS_ERR_NOMEM, "ecu: out of memory");
	}
	(*out)->t = t;
	return HS_OK;
}

hs_status hs_ecu_open(const char *link, hs_ecu **out, hs_err *err)
{
	*out = NULL;
	hs_link_spec spec;
	hs_transport *t;
	hs_status st = hs_link_spec_parse(link, false, &spec, err);
	if (!st)
		st = hs_transport_open_client(&spec, &t, err);
	if (!st)
		st = hs_ecu_open_transport(t, out, err);
	return st;
}

void hs_ecu_close(hs_ecu *e)
{
	if (!e)
		return;
	hs_transport_close(e->t);
	free(e);
}

static uint64_t mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

hs_status hs_ecu_send(hs_ecu *e, const double *duty, unsigned n_axes, uint64_t time_ns,
		      uint32_t *seq)
{
	if (n_axes < 1 || n_axes > HS_PROTO_MAX_AXES)
		return HS_ERR_INVALID;
	hs_command m = {.h = {.seq = e->seq, .time_ns = time_ns ? time_ns : mono_ns()},
			.n_axes = (uint8_t)n_axes};
	for (unsigned k = 0; k < n_axes; k++)
		m.duty[k] = (float)duty[k];
	size_t len = hs_proto_encode_command(&m, e->tx, sizeof e->tx);
	if (seq)
		*seq = e->seq;
	e->seq++;
	if (!len || !hs_transport_send(e->t, e->tx, len, NULL)) {
		e->c.send_failed++;
		return HS_ERR_IO;
	}
	e->c.sent++;
	return HS_OK;
}

hs_status hs_ecu_recv(hs_ecu *e, hs_reply *out, int timeout_ms, hs_err *err)
{
	uint64_t until = mono_ns() + (uint64_t)(timeout_ms > 0 ? timeout_ms : 0) * 1000000u;
	for (;;) {
		bool bad = false;
		ssize_t n = hs_transport_recv(e->t, e->rx, sizeof e->rx, NULL, &bad);
		if (bad) {
			e->c.rejected[HS_REJ_FRAMING]++;
			continue;
		}
		if (n > 0) {
			hs_reject r = hs_proto_decode_reply(e->rx, (size_t)n, out);
			if (r == HS_REJ_NONE) {
				e->c.replies++;
				memcpy(e->last, e->rx, (size_t)n);
				e->last_len = (size_t)n;
				return HS_OK;
			}
			hs_error_msg em;
			if (r == HS_REJ_TYPE &&
			    hs_proto_decode_error(e->rx, (size_t)n, &em) == HS_REJ_NONE) {
				e->c.error_frames++;
				return hs_fail(
				    err, HS_ERR_PROTO,
				    "hilsim refused command %u: protocol version mismatch "
				    "(it speaks version %u)",
				    em.echo_seq, em.supported_version);
			}
			e->c.rejected[r]++;
			continue;
		}
		uint64_t now = mono_ns();
		if (now >= until)
			return HS_ERR_TIMEOUT;
		struct pollfd p = {.fd = hs_transport_fd(e->t), .events = POLLIN};
		int wait_ms = (int)((until - now + 999999) / 1000000);
		poll(&p, 1, wait_ms);
	}
}

const uint8_t *hs_ecu_last_frame(const hs_ecu *e, size_t *len)
{
	*len = e->last_len;
	return e->last;
}

void hs_ecu_counts_get(const hs_ecu *e, hs_ecu_counts *out)
{
	*out = e->c;
}
