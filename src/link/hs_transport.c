/* Link specs and the transport dispatch. */
#include <arpa/inet.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hs_transport_impl.h"

static bool parse_port(const char *s, unsigned *port)
{
	char *end;
	unsigned long v = strtoul(s, &end, 10);
	if (end == s || *end != '\0' || v > 65535)
		return false;
	*port = (unsigned)v;
	return true;
}

hs_status hs_link_spec_parse(const char *spec, bool server, hs_link_spec *out, hs_err *err)
{
	(void)server; /* udp:PORT is 127.0.0.1:PORT on both sides */
	memset(out, 0, sizeof *out);
	if (strncmp(spec, "udp:", 4) == 0) {
		out->kind = HS_TRANSPORT_UDP;
		char host[64] = "127.0.0.1";
		const char *rest = spec + 4, *colon = strrchr(rest, ':');
		unsigned port;
		if (colon) {
			size_t hl = (size_t)(colon - rest);
			if (hl == 0 || hl >= sizeof host)
				return hs_fail(err, HS_ERR_INVALID, "link '%s': bad address", spec);
			memcpy(host, rest, hl);
			host[hl] = '\0';
			rest = colon + 1;
		}
		if (!parse_port(rest, &port))
			return hs_fail(err, HS_ERR_INVALID, "link '%s': port '%s' is not 0..65535",
				       spec, rest);
		if (inet_pton(AF_INET, host, &out->addr.addr_be) != 1)
			return hs_fail(err, HS_ERR_INVALID,
				       "link '%s': '%s' is not an IPv4 address", spec, host);
		out->addr.port_be = htons((uint16_t)port);
		return HS_OK;
	}
	if (strncmp(spec, "serial:", 7) == 0) {
		out->kind = HS_TRANSPORT_SERIAL;
		out->baud = 115200;
		snprintf(out->path, sizeof out->path, "%s", spec + 7);
		char *colon = strrchr(out->path, ':');
		if (colon) {
			unsigned baud;
			char *end;
			unsigned long v = strtoul(colon + 1, &end, 10);
			baud = (unsigned)v;
			if (end == colon + 1 || *end != '\0')
				return hs_fail(err, HS_ERR_INVALID,
					       "link '%s': baud '%s' is not a number", spec,
					       colon + 1);
			out->baud = baud;
			*colon = '\0';
		}
		if (out->path[0] != '/')
			return hs_fail(err, HS_ERR_INVALID, "link '%s': serial needs a device path",
				       spec);
		return HS_OK;
	}
	return hs_fail(err, HS_ERR_INVALID,
		       "link '%s': expected udp:PORT, udp:ADDR:PORT or serial:/dev/TTY[:BAUD]",
		       spec);
}

hs_status hs_transport_open_server(const hs_link_spec *s, hs_transport **out, hs_err *err)
{
	return s->kind == HS_TRANSPORT_UDP ? hs_udp_open(s, true, out, err)
					   : hs_serial_open(s, out, err);
}

hs_status hs_transport_open_client(const hs_link_spec *s, hs_transport **out, hs_err *err)
{
	return s->kind == HS_TRANSPORT_UDP ? hs_udp_open(s, false, out, err)
					   : hs_serial_open(s, out, err);
}

hs_status hs_transport_open_serial_fd(int fd, unsigned baud, bool raw, hs_transport **out,
				      hs_err *err)
{
	return hs_serial_wrap_fd(fd, baud, raw, out, err);
}

void hs_transport_close(hs_transport *t)
{
	if (t)
		t->vt->close(t);
}

ssize_t hs_transport_recv(hs_transport *t, uint8_t *buf, size_t cap, hs_peer *from, bool *bad)
{
	*bad = false;
	return t->vt->recv(t, buf, cap, from, bad);
}

bool hs_transport_send(hs_transport *t, const uint8_t *buf, size_t len, const hs_peer *to)
{
	return t->vt->send(t, buf, len, to);
}

int hs_transport_fd(const hs_transport *t)
{
	return t->fd;
}

hs_transport_kind hs_transport_kind_of(const hs_transport *t)
{
	return t->kind;
}

unsigned hs_transport_local_port(const hs_transport *t)
{
	struct sockaddr_in a;
	socklen_t len = sizeof a;
	if (t->kind != HS_TRANSPORT_UDP || getsockname(t->fd, (struct sockaddr *)&a, &len) != 0)
		return 0;
	return ntohs(a.sin_port);
}

uint64_t hs_transport_kernel_drops(const hs_transport *t)
{
	return t->kernel_drops;
}
