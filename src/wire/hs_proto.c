/* Wire codec: explicit little-endian byte packing, so the layout is the
 * same on any host and no struct padding leaks onto the wire.
 *
 * Freestanding: only <stdint.h>, <stddef.h>, <stdbool.h> and <string.h>,
 * no allocation, no OS. The host build (HS_WIRE_ZLIB) takes the CRC from
 * zlib, which is faster; firmware uses the core's own (hilsim/crc32.h). */
#include <string.h>

#include "hilsim/crc32.h"
#include "hilsim/proto.h"
#include "hs_bytes.h"

#ifdef HS_WIRE_ZLIB
#include <zlib.h>
#endif

const char *hs_reject_name(hs_reject r)
{
	static const char *const names[HS_REJ_COUNT] = {
	    "none",     "short",    "long", "bad_magic", "bad_crc",   "version",  "unknown_type",
	    "bad_axes", "bad_duty", "peer", "framing",   "not_owner", "stale_seq"};
	return r < HS_REJ_COUNT ? names[r] : "?";
}

size_t hs_proto_command_size(unsigned n)
{
	return HS_PROTO_HEADER_SIZE + 4 + 4 * (size_t)n + HS_PROTO_CRC_SIZE;
}

size_t hs_proto_reply_size(unsigned n, bool telemetry)
{
	return HS_PROTO_HEADER_SIZE + 16 + (telemetry ? 24u : 12u) * (size_t)n + HS_PROTO_CRC_SIZE;
}

size_t hs_proto_error_size(void)
{
	return HS_PROTO_HEADER_SIZE + 8 + HS_PROTO_CRC_SIZE;
}

size_t hs_proto_control_size(void)
{
	return HS_PROTO_HEADER_SIZE + HS_PROTO_CRC_SIZE;
}

size_t hs_proto_info_size(unsigned n)
{
	return HS_PROTO_HEADER_SIZE + 24 + 12 * (size_t)n + HS_PROTO_CRC_SIZE;
}

size_t hs_proto_stats_size(unsigned n)
{
	return HS_PROTO_HEADER_SIZE + 4 + 8 * (size_t)n + HS_PROTO_CRC_SIZE;
}

uint32_t hs_proto_crc32(const uint8_t *p, size_t len)
{
#ifdef HS_WIRE_ZLIB
	return (uint32_t)crc32(crc32(0L, Z_NULL, 0), p, (uInt)len);
#else
	return hs_crc32_sw(0, p, len);
#endif
}

static void put_header(uint8_t *p, const hs_msg_header *h, uint8_t type)
{
	put16(p, HS_PROTO_MAGIC);
	p[2] = HS_PROTO_VERSION;
	p[3] = type;
	put32(p + 4, h->seq);
	put64(p + 8, h->time_ns);
}

static size_t seal(uint8_t *buf, size_t size)
{
	put32(buf + size - 4, hs_proto_crc32(buf, size - 4));
	return size;
}

size_t hs_proto_encode_command(const hs_command *m, uint8_t *buf, size_t cap)
{
	if (m->n_axes < 1 || m->n_axes > HS_PROTO_MAX_AXES)
		return 0;
	size_t size = hs_proto_command_size(m->n_axes);
	if (cap < size)
		return 0;
	put_header(buf, &m->h, HS_MSG_COMMAND);
	buf[16] = m->n_axes;
	buf[17] = m->flags;
	put16(buf + 18, 0);
	for (unsigned k = 0; k < m->n_axes; k++)
		putf32(buf + 20 + 4 * k, m->duty[k]);
	return seal(buf, size);
}

size_t hs_proto_encode_reply(const hs_reply *m, uint8_t *buf, size_t cap)
{
	if (m->n_axes < 1 || m->n_axes > HS_PROTO_MAX_AXES)
		return 0;
	bool tel = m->reply_flags & HS_REPLY_TELEMETRY;
	size_t size = hs_proto_reply_size(m->n_axes, tel);
	if (cap < size)
		return 0;
	put_header(buf, &m->h, HS_MSG_REPLY);
	put32(buf + 16, m->echo_seq);
	buf[20] = m->n_axes;
	buf[21] = m->status;
	buf[22] = m->reply_flags;
	buf[23] = 0;
	put64(buf + 24, m->sim_time_ns);
	uint8_t *p = buf + 32;
	for (unsigned k = 0; k < m->n_axes; k++) {
		const hs_reply_axis *a = &m->axis[k];
		put64(p, (uint64_t)a->count);
		p[8] = a->io;
		p[9] = a->flags;
		put16(p + 10, 0);
		p += 12;
		if (tel) {
			putf32(p, a->omega_rad_s);
			putf32(p + 4, a->current_A);
			putf32(p + 8, a->voltage_V);
			p += 12;
		}
	}
	return seal(buf, size);
}

size_t hs_proto_encode_error(const hs_error_msg *m, uint8_t *buf, size_t cap)
{
	size_t size = hs_proto_error_size();
	if (cap < size)
		return 0;
	put_header(buf, &m->h, HS_MSG_ERROR);
	put32(buf + 16, m->echo_seq);
	buf[20] = m->code;
	buf[21] = m->supported_version;
	put16(buf + 22, 0);
	return seal(buf, size);
}

hs_reject hs_proto_check(const uint8_t *buf, size_t len, hs_msg_header *h)
{
	if (len < HS_PROTO_HEADER_SIZE + HS_PROTO_CRC_SIZE)
		return HS_REJ_SHORT;
	if (get16(buf) != HS_PROTO_MAGIC)
		return HS_REJ_MAGIC;
	if (get32(buf + len - 4) != hs_proto_crc32(buf, len - 4))
		return HS_REJ_CRC;
	h->version = buf[2];
	h->type = buf[3];
	h->seq = get32(buf + 4);
	h->time_ns = get64(buf + 8);
	if (h->version != HS_PROTO_VERSION)
		return HS_REJ_VERSION;
	return HS_REJ_NONE;
}

static hs_reject exact_size(size_t len, size_t want)
{
	return len < want ? HS_REJ_SHORT : len > want ? HS_REJ_LONG : HS_REJ_NONE;
}

hs_reject hs_proto_decode_command(const uint8_t *buf, size_t len, unsigned expect_axes,
				  hs_command *out)
{
	hs_reject r = hs_proto_check(buf, len, &out->h);
	if (r)
		return r;
	if (out->h.type != HS_MSG_COMMAND)
		return HS_REJ_TYPE;
	if (len < HS_PROTO_HEADER_SIZE + 4 + HS_PROTO_CRC_SIZE)
		return HS_REJ_SHORT;
	unsigned n = buf[16];
	if (n < 1 || n > HS_PROTO_MAX_AXES || (expect_axes && n != expect_axes))
		return HS_REJ_AXES;
	if ((r = exact_size(len, hs_proto_command_size(n))))
		return r;
	out->n_axes = (uint8_t)n;
	out->flags = buf[17];
	for (unsigned k = 0; k < n; k++) {
		out->duty[k] = getf32(buf + 20 + 4 * k);
		if (!finite_f32(out->duty[k]))
			return HS_REJ_DUTY;
	}
	return HS_REJ_NONE;
}

hs_reject hs_proto_decode_reply(const uint8_t *buf, size_t len, hs_reply *out)
{
	hs_reject r = hs_proto_check(buf, len, &out->h);
	if (r)
		return r;
	if (out->h.type != HS_MSG_REPLY)
		return HS_REJ_TYPE;
	if (len < HS_PROTO_HEADER_SIZE + 16 + HS_PROTO_CRC_SIZE)
		return HS_REJ_SHORT;
	unsigned n = buf[20];
	if (n < 1 || n > HS_PROTO_MAX_AXES)
		return HS_REJ_AXES;
	bool tel = buf[22] & HS_REPLY_TELEMETRY;
	if ((r = exact_size(len, hs_proto_reply_size(n, tel))))
		return r;
	out->echo_seq = get32(buf + 16);
	out->n_axes = (uint8_t)n;
	out->status = buf[21];
	out->reply_flags = buf[22];
	out->sim_time_ns = get64(buf + 24);
	const uint8_t *p = buf + 32;
	for (unsigned k = 0; k < n; k++) {
		hs_reply_axis *a = &out->axis[k];
		a->count = (int64_t)get64(p);
		a->io = p[8];
		a->flags = p[9];
		p += 12;
		a->omega_rad_s = a->current_A = a->voltage_V = 0.0f;
		if (tel) {
			a->omega_rad_s = getf32(p);
			a->current_A = getf32(p + 4);
			a->voltage_V = getf32(p + 8);
			p += 12;
		}
	}
	return HS_REJ_NONE;
}

hs_reject hs_proto_decode_error(const uint8_t *buf, size_t len, hs_error_msg *out)
{
	hs_reject r = hs_proto_check(buf, len, &out->h);
	if (r && r != HS_REJ_VERSION)
		return r;
	if (out->h.type != HS_MSG_ERROR)
		return HS_REJ_TYPE;
	if ((r = exact_size(len, hs_proto_error_size())))
		return r;
	out->echo_seq = get32(buf + 16);
	out->code = buf[20];
	out->supported_version = buf[21];
	return HS_REJ_NONE;
}

size_t hs_proto_encode_control(const hs_msg_header *h, uint8_t type, uint8_t *buf, size_t cap)
{
	size_t size = hs_proto_control_size();
	if (cap < size || !(type == HS_MSG_HELLO || type == HS_MSG_RESET || type == HS_MSG_BYE ||
			    type == HS_MSG_STATS_REQ))
		return 0;
	put_header(buf, h, type);
	return seal(buf, size);
}

size_t hs_proto_encode_info(const hs_info *m, uint8_t *buf, size_t cap)
{
	if (m->n_axes < 1 || m->n_axes > HS_PROTO_MAX_AXES)
		return 0;
	size_t size = hs_proto_info_size(m->n_axes);
	if (cap < size)
		return 0;
	put_header(buf, &m->h, HS_MSG_INFO);
	buf[16] = m->protocol;
	buf[17] = m->n_axes;
	buf[18] = m->policy;
	buf[19] = m->flags;
	put32(buf + 20, m->session_id);
	put32(buf + 24, m->build_id);
	put64(buf + 28, m->dt_ns);
	put32(buf + 36, m->watchdog_periods);
	uint8_t *p = buf + 40;
	for (unsigned k = 0; k < m->n_axes; k++, p += 12) {
		put32(p, m->axis[k].cpr);
		p[4] = m->axis[k].counter_bits;
		p[5] = m->axis[k].duty_mode;
		p[6] = m->axis[k].quadrature;
		p[7] = 0;
		putf32(p + 8, m->axis[k].gear_ratio);
	}
	return seal(buf, size);
}

size_t hs_proto_encode_stats(const hs_stats_msg *m, uint8_t *buf, size_t cap)
{
	if (m->n > HS_STATS_MAX)
		return 0;
	size_t size = hs_proto_stats_size(m->n);
	if (cap < size)
		return 0;
	put_header(buf, &m->h, HS_MSG_STATS);
	buf[16] = m->n;
	buf[17] = buf[18] = buf[19] = 0;
	for (unsigned k = 0; k < m->n; k++)
		put64(buf + 20 + 8 * k, m->value[k]);
	return seal(buf, size);
}

hs_reject hs_proto_decode_control(const uint8_t *buf, size_t len, hs_msg_header *out)
{
	hs_reject r = hs_proto_check(buf, len, out);
	if (r)
		return r;
	if (!(out->type == HS_MSG_HELLO || out->type == HS_MSG_RESET || out->type == HS_MSG_BYE ||
	      out->type == HS_MSG_STATS_REQ))
		return HS_REJ_TYPE;
	return exact_size(len, hs_proto_control_size());
}

hs_reject hs_proto_decode_info(const uint8_t *buf, size_t len, hs_info *out)
{
	hs_reject r = hs_proto_check(buf, len, &out->h);
	if (r)
		return r;
	if (out->h.type != HS_MSG_INFO)
		return HS_REJ_TYPE;
	if (len < hs_proto_info_size(0))
		return HS_REJ_SHORT;
	unsigned n = buf[17];
	if (n < 1 || n > HS_PROTO_MAX_AXES)
		return HS_REJ_AXES;
	if ((r = exact_size(len, hs_proto_info_size(n))))
		return r;
	out->protocol = buf[16];
	out->n_axes = (uint8_t)n;
	out->policy = buf[18];
	out->flags = buf[19];
	out->session_id = get32(buf + 20);
	out->build_id = get32(buf + 24);
	out->dt_ns = get64(buf + 28);
	out->watchdog_periods = get32(buf + 36);
	const uint8_t *p = buf + 40;
	for (unsigned k = 0; k < n; k++, p += 12) {
		out->axis[k].cpr = get32(p);
		out->axis[k].counter_bits = p[4];
		out->axis[k].duty_mode = p[5];
		out->axis[k].quadrature = p[6];
		out->axis[k].gear_ratio = getf32(p + 8);
	}
	return HS_REJ_NONE;
}

hs_reject hs_proto_decode_stats(const uint8_t *buf, size_t len, hs_stats_msg *out)
{
	hs_reject r = hs_proto_check(buf, len, &out->h);
	if (r)
		return r;
	if (out->h.type != HS_MSG_STATS)
		return HS_REJ_TYPE;
	if (len < hs_proto_stats_size(0))
		return HS_REJ_SHORT;
	unsigned n = buf[16];
	if (n > HS_STATS_MAX)
		return HS_REJ_LONG;
	if ((r = exact_size(len, hs_proto_stats_size(n))))
		return r;
	out->n = (uint8_t)n;
	for (unsigned k = 0; k < n; k++)
		out->value[k] = get64(buf + 20 + 8 * k);
	return HS_REJ_NONE;
}
