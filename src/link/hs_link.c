/* Server-side link: decode, filter, count; keep the newest command. */
#include <arpa/inet.h>
#include <poll.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/link.h"

struct hs_link {
	hs_transport *t;
	hs_link_cfg cfg;
	hs_peer peer; /* last valid sender */
	_Atomic bool has_peer;
	_Atomic uint64_t frames, commands, rejected[HS_REJ_COUNT], replies, replies_dropped,
	    errors_sent;
	uint8_t rx[HS_PROTO_MAX_FRAME];
	uint8_t tx[HS_PROTO_MAX_FRAME];
};

#define INC(x) atomic_fetch_add_explicit(&(x), 1, memory_order_relaxed)

hs_status hs_link_parse_allow(const char *list, hs_link_cfg *cfg, hs_err *err)
{
	char buf[512];
	snprintf(buf, sizeof buf, "%s", list);
	cfg->n_allow = 0;
	cfg->allow_any = false;
	if (strcmp(list, "any") == 0) {
		cfg->allow_any = true;
		return HS_OK;
	}
	for (char *save, *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		if (cfg->n_allow == HS_LINK_MAX_ALLOW)
			return hs_fail(err, HS_ERR_INVALID, "--allow: at most %d addresses",
				       HS_LINK_MAX_ALLOW);
		if (inet_pton(AF_INET, tok, &cfg->allow[cfg->n_allow]) != 1)
			return hs_fail(err, HS_ERR_INVALID, "--allow '%s': not an IPv4 address",
				       tok);
		cfg->n_allow++;
	}
	if (cfg->n_allow == 0)
		return hs_fail(err, HS_ERR_INVALID, "--allow '%s': no address", list);
	return HS_OK;
}

hs_status hs_link_check_exposure(const hs_link_spec *spec, const hs_link_cfg *cfg, bool *exposed,
				 hs_err *err)
{
	*exposed = false;
	if (spec->kind != HS_TRANSPORT_UDP)
		return HS_OK;
	uint32_t a = ntohl(spec->addr.sin_addr.s_addr);
	if ((a >> 24) == 127) /* 127.0.0.0/8: this machine only */
		return HS_OK;
	*exposed = true;
	if (cfg->n_allow == 0 && !cfg->allow_any) {
		char ip[INET_ADDRSTRLEN];
		inet_ntop(AF_INET, &spec->addr.sin_addr, ip, sizeof ip);
		return hs_fail(err, HS_ERR_INVALID,
			       "link udp:%s:%u can be reached from other machines%s; say who may "
			       "command the motor: --allow ADDR[,ADDR...], or --allow any",
			       ip, ntohs(spec->addr.sin_port),
			       a == 0 ? " (0.0.0.0: every interface)" : "");
	}
	return HS_OK;
}

hs_status hs_link_new(hs_transport *t, const hs_link_cfg *cfg, hs_link **out, hs_err *err)
{
	*out = NULL;
	if (cfg->n_axes < 1 || cfg->n_axes > HS_PROTO_MAX_AXES)
		return hs_fail(err, HS_ERR_INVALID, "link: axes = %u: must be 1..%u", cfg->n_axes,
			       HS_PROTO_MAX_AXES);
	hs_link *l = calloc(1, sizeof *l);
	if (!l)
		return hs_fail(err, HS_ERR_NOMEM, "link: out of memory");
	l->t = t;
	l->cfg = *cfg;
	*out = l;
	return HS_OK;
}

void hs_link_free(hs_link *l)
{
	if (!l)
		return;
	hs_transport_close(l->t);
	free(l);
}

static bool allowed(const hs_link *l, const hs_peer *from)
{
	if (l->cfg.n_allow == 0 || hs_transport_kind_of(l->t) != HS_TRANSPORT_UDP)
		return true;
	for (unsigned k = 0; k < l->cfg.n_allow; k++)
		if (l->cfg.allow[k].s_addr == from->addr.sin_addr.s_addr)
			return true;
	return false;
}

/* One frame: NULL result if nothing waits; otherwise decoded or rejected. */
static int take_frame(hs_link *l, hs_command *cmd)
{
	hs_peer from = {0};
	bool bad = false;
	ssize_t n = hs_transport_recv(l->t, l->rx, sizeof l->rx, &from, &bad);
	if (n <= 0 && !bad)
		return -1; /* nothing waiting (or a hard error: nothing to read either) */
	INC(l->frames);
	if (bad) {
		bool udp = hs_transport_kind_of(l->t) == HS_TRANSPORT_UDP;
		INC(l->rejected[udp ? HS_REJ_LONG : HS_REJ_FRAMING]);
		return 0;
	}
	if (!allowed(l, &from)) {
		INC(l->rejected[HS_REJ_PEER]);
		return 0;
	}
	hs_reject r = hs_proto_decode_command(l->rx, (size_t)n, l->cfg.n_axes, cmd);
	if (r == HS_REJ_VERSION) {
		/* another version: say so, rather than stay silent */
		hs_error_msg em = {.h = {.seq = cmd->h.seq},
				   .echo_seq = cmd->h.seq,
				   .code = HS_ERRCODE_VERSION,
				   .supported_version = HS_PROTO_VERSION};
		size_t len = hs_proto_encode_error(&em, l->tx, sizeof l->tx);
		if (len && hs_transport_send(l->t, l->tx, len, from.valid ? &from : NULL))
			INC(l->errors_sent);
	}
	if (r != HS_REJ_NONE) {
		INC(l->rejected[r]);
		return 0;
	}
	if (from.valid)
		l->peer = from;
	atomic_store_explicit(&l->has_peer, true, memory_order_release);
	INC(l->commands);
	return 1;
}

bool hs_link_recv(hs_link *l, hs_command *cmd, unsigned *frames_left)
{
	while (*frames_left > 0) {
		int r = take_frame(l, cmd);
		if (r < 0)
			return false;
		(*frames_left)--;
		if (r == 1)
			return true;
	}
	return false;
}

bool hs_link_recv_one(hs_link *l, hs_command *cmd)
{
	for (int r; (r = take_frame(l, cmd)) >= 0;)
		if (r == 1)
			return true;
	return false;
}

bool hs_link_wait(hs_link *l, int timeout_ms)
{
	struct pollfd p = {.fd = hs_transport_fd(l->t), .events = POLLIN};
	return poll(&p, 1, timeout_ms) > 0;
}

bool hs_link_send_frame(hs_link *l, const uint8_t *frame, size_t len)
{
	if (!atomic_load_explicit(&l->has_peer, memory_order_acquire))
		return false;
	bool ok = len && hs_transport_send(l->t, frame, len, l->peer.valid ? &l->peer : NULL);
	INC(*(ok ? &l->replies : &l->replies_dropped));
	return ok;
}

bool hs_link_send_reply(hs_link *l, const hs_reply *r)
{
	size_t len = hs_proto_encode_reply(r, l->tx, sizeof l->tx);
	return hs_link_send_frame(l, l->tx, len);
}

bool hs_link_has_peer(const hs_link *l)
{
	return atomic_load_explicit(&((hs_link *)l)->has_peer, memory_order_acquire);
}

void hs_link_counts_get(const hs_link *l, hs_link_counts *out)
{
	hs_link *m = (hs_link *)l;
	memset(out, 0, sizeof *out);
	out->frames = atomic_load(&m->frames);
	out->commands = atomic_load(&m->commands);
	for (int k = 0; k < HS_REJ_COUNT; k++) {
		out->rejected[k] = atomic_load(&m->rejected[k]);
		out->rejected_total += out->rejected[k];
	}
	out->replies = atomic_load(&m->replies);
	out->replies_dropped = atomic_load(&m->replies_dropped);
	out->errors_sent = atomic_load(&m->errors_sent);
}

hs_transport *hs_link_transport(hs_link *l)
{
	return l->t;
}
