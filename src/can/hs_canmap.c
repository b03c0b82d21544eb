/* CAN mapping files and the frames they describe (see hilsim/canmap.h). */
#include <libgen.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../config/hs_ini.h"
#include "hilsim/canmap.h"
#include "hilsim/units.h"

static const char *const qty_names[HS_CQ_COUNT] = {
    [HS_CQ_COUNTS] = "counts",       [HS_CQ_SPEED_RAD_S] = "speed_rad_s",
    [HS_CQ_SPEED_RPM] = "speed_rpm", [HS_CQ_CURRENT_A] = "current_A",
    [HS_CQ_VOLTAGE_V] = "voltage_V", [HS_CQ_STATUS] = "status",
    [HS_CQ_ALIVE] = "alive",         [HS_CQ_CRC8] = "crc8",
    [HS_CQ_ZERO] = "zero",
};

const char *hs_can_qty_name(hs_can_qty q)
{
	return q < HS_CQ_COUNT ? qty_names[q] : "?";
}

/* ---- E2E ---- */

uint8_t hs_crc8_j1850(uint8_t crc, const uint8_t *p, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		crc ^= p[i];
		for (int b = 0; b < 8; b++)
			crc = (uint8_t)((crc & 0x80u) ? ((unsigned)crc << 1) ^ 0x1Du
						      : (unsigned)crc << 1);
	}
	return crc;
}

uint8_t hs_can_e2e_crc(const hs_can_e2e *e, const uint8_t *data, unsigned dlc)
{
	uint8_t buf[HS_CAN_MAX_DATA];
	memcpy(buf, data, dlc);
	hs_dbc_set_raw(buf, e->crc, 0);
	uint8_t id[2] = {(uint8_t)(e->data_id & 0xFFu), (uint8_t)(e->data_id >> 8)};
	uint8_t c = hs_crc8_j1850(0xFFu, id, 2);
	return (uint8_t)(hs_crc8_j1850(c, buf, dlc) ^ 0xFFu);
}

static uint64_t width_mask(const hs_dbc_signal *s)
{
	return s->length >= 64 ? UINT64_MAX : (1ull << s->length) - 1;
}

void hs_can_e2e_seal(const hs_can_e2e *e, uint8_t *data, unsigned dlc, hs_can_tx_state *st)
{
	if (!e->alive)
		return;
	hs_dbc_set_raw(data, e->alive, st->alive & width_mask(e->alive));
	st->alive = (st->alive + 1) & width_mask(e->alive);
	hs_dbc_set_raw(data, e->crc, hs_can_e2e_crc(e, data, dlc));
}

bool hs_can_e2e_check(const hs_can_e2e *e, const uint8_t *data, unsigned dlc, hs_can_rx_state *st)
{
	if (!e->alive)
		return true;
	if (hs_dbc_get_raw(data, e->crc) != hs_can_e2e_crc(e, data, dlc)) {
		st->crc_errors++;
		return false;
	}
	uint64_t a = hs_dbc_get_raw(data, e->alive);
	if (st->have_alive) {
		uint64_t d = (a - st->last_alive) & width_mask(e->alive);
		if (d == 0) {
			st->repeated++;
			return false;
		}
		if (d > 1)
			st->lost += d - 1;
	}
	st->have_alive = true;
	st->last_alive = a;
	return true;
}

/* ---- frames ---- */

/* A reply's channel as the wire carries it: floats for the analogue ones. */
static double wire_value(const hs_hil_reply *r, hs_role role, unsigned axis)
{
	double v = hs_hil_reply_get(r, role, axis, 0.0);
	return role == HS_ROLE_COUNTS ? v : (double)(float)v;
}

void hs_can_tx_fill(const hs_can_map *m, int k, const hs_hil_reply *r, hs_can_tx_state *st,
		    uint8_t *data)
{
	const hs_can_tx *t = &m->tx[k];
	unsigned axes = hs_hil_reply_axes(r);
	memset(data, 0, t->msg->dlc);
	for (int f = 0; f < t->n_fields; f++) {
		const hs_can_field *fd = &t->field[f];
		unsigned a = fd->axis < axes ? (unsigned)fd->axis : 0u;
		double v = 0.0;
		switch (fd->q) {
		case HS_CQ_COUNTS:
			hs_dbc_encode_wrapped(data, fd->sig,
					      (int64_t)wire_value(r, HS_ROLE_COUNTS, a));
			continue;
		case HS_CQ_SPEED_RAD_S: v = wire_value(r, HS_ROLE_SPEED_RAD_S, a); break;
		case HS_CQ_SPEED_RPM:
			v = wire_value(r, HS_ROLE_SPEED_RAD_S, a) * 60.0 / HS_TWO_PI;
			break;
		case HS_CQ_CURRENT_A: v = wire_value(r, HS_ROLE_CURRENT_A, a); break;
		case HS_CQ_VOLTAGE_V: v = wire_value(r, HS_ROLE_VOLTAGE_V, a); break;
		case HS_CQ_STATUS: v = r->status; break;
		case HS_CQ_ALIVE:
		case HS_CQ_CRC8:
		case HS_CQ_ZERO:
		default: continue;
		}
		if (!hs_dbc_encode(data, fd->sig, v))
			st->saturated++;
	}
	hs_can_e2e_seal(&t->e2e, data, t->msg->dlc, st);
}

/* ---- bus load ---- */

unsigned hs_can_frame_bits(bool extended, unsigned dlc)
{
	unsigned n = 8 * dlc;
	return extended ? 67 + n + (54 + n - 1) / 4 : 47 + n + (34 + n - 1) / 4;
}

double hs_can_bus_load_pct(const hs_can_map *m, double cmd_period_s, double bitrate,
			   double *frames_per_s)
{
	double bits = hs_can_frame_bits(m->cmd->extended, m->cmd->dlc) / cmd_period_s;
	double fps = 1.0 / cmd_period_s;
	for (int k = 0; k < m->n_tx; k++) {
		bits += hs_can_frame_bits(m->tx[k].msg->extended, m->tx[k].msg->dlc) /
			m->tx[k].period_s;
		fps += 1.0 / m->tx[k].period_s;
	}
	if (frames_per_s)
		*frames_per_s = fps;
	return 100.0 * bits / bitrate;
}

/* ---- the mapping file ---- */

typedef hs_ini_kv kv;
typedef hs_ini_table keys;

static kv *find(keys *c, const char *sec, const char *key)
{
	return hs_ini_table_find(c, sec, key);
}

/* A signal that does not fit its frame, where a map uses it: refused. */
static const hs_dbc_signal *unfit(const hs_can_map *m, const hs_dbc_message *msg,
				  const hs_dbc_signal *s, int line, hs_err *err)
{
	hs_fail(err, HS_ERR_INVALID,
		"%s:%d: %s's signal %s (%s line %d): %u|%u does not fit the %u-byte frame", m->path,
		line, msg->name, s->name, m->dbc.path, s->line, s->start_bit, s->length, msg->dlc);
	return NULL;
}

/* A multiplexed signal, where a map uses it: refused (hilsim reads and
 * writes every mapped signal in every frame). */
static const hs_dbc_signal *multiplexed(const hs_can_map *m, const hs_dbc_message *msg,
					const hs_dbc_signal *s, int line, hs_err *err)
{
	hs_fail(err, HS_ERR_INVALID,
		"%s:%d: %s's signal %s (%s line %d) is multiplexed (m%u): a map cannot use "
		"multiplexed signals",
		m->path, line, msg->name, s->name, m->dbc.path, s->line, s->mux_value);
	return NULL;
}

static const hs_dbc_signal *signal_of(const hs_can_map *m, const hs_dbc_message *msg, const kv *e,
				      hs_err *err)
{
	const hs_dbc_signal *s = hs_dbc_signal_by_name(msg, e->value);
	if (!s)
		hs_fail(err, HS_ERR_INVALID, "%s:%d: [%s] %s = %s: no signal %s in %s's frame %s",
			m->path, e->line, e->section, e->key, e->value, e->value, m->dbc.path,
			msg->name);
	else if (!s->fits)
		return unfit(m, msg, s, e->line, err);
	else if (s->multiplexed)
		return multiplexed(m, msg, s, e->line, err);
	return s;
}

static hs_status parse_data_id(const hs_can_map *m, keys *c, const char *sec,
			       const hs_dbc_message *msg, hs_can_e2e *e2e, hs_err *err)
{
	kv *e = find(c, sec, "data_id");
	e2e->data_id = (uint16_t)(msg->id & 0xFFFFu);
	if (!e)
		return HS_OK;
	char *end;
	unsigned long v = strtoul(e->value, &end, 0);
	if (end == e->value || *end || v > 0xFFFF)
		return hs_fail(err, HS_ERR_INVALID, "%s:%d: [%s] data_id = %s: must be 0..0xFFFF",
			       m->path, e->line, sec, e->value);
	e2e->data_id = (uint16_t)v;
	return HS_OK;
}

static hs_status parse_command(hs_can_map *m, keys *c, hs_err *err)
{
	kv *f = find(c, "command", "frame");
	if (!f)
		return hs_fail(err, HS_ERR_PARSE, "%s: [command] frame = NAME: missing", m->path);
	if (!(m->cmd = hs_dbc_message_by_name(&m->dbc, f->value)))
		return hs_fail(err, HS_ERR_INVALID,
			       "%s:%d: [command] frame = %s: no such frame in %s", m->path, f->line,
			       f->value, m->dbc.path);
	for (unsigned a = 0; a < HS_PROTO_MAX_AXES; a++) {
		char key[16];
		snprintf(key, sizeof key, "duty_%u", a);
		kv *e = find(c, "command", key);
		if (!e)
			break;
		if (!(m->duty[a] = signal_of(m, m->cmd, e, err)))
			return HS_ERR_INVALID;
		m->n_axes = a + 1;
	}
	if (!m->n_axes)
		return hs_fail(err, HS_ERR_PARSE, "%s: [command] duty_0 = SIGNAL: missing",
			       m->path);
	kv *al = find(c, "command", "alive"), *cr = find(c, "command", "crc");
	if (!!al != !!cr)
		return hs_fail(err, HS_ERR_PARSE,
			       "%s:%d: [command]: E2E needs both alive = and crc = (or neither)",
			       m->path, (al ? al : cr)->line);
	if (al && (!(m->cmd_e2e.alive = signal_of(m, m->cmd, al, err)) ||
		   !(m->cmd_e2e.crc = signal_of(m, m->cmd, cr, err))))
		return HS_ERR_INVALID;
	if (cr && m->cmd_e2e.crc->length != 8)
		return hs_fail(err, HS_ERR_INVALID,
			       "%s:%d: [command] crc = %s: a CRC-8 needs 8 bits", m->path, cr->line,
			       cr->value);
	return parse_data_id(m, c, "command", m->cmd, &m->cmd_e2e, err);
}

/* [bus] brs = on | off: CAN FD's bit-rate switch (on: the data phase at
 * the interface's dbitrate, as FD buses run; off: all at the nominal rate). */
static hs_status parse_bus(hs_can_map *m, keys *c, hs_err *err)
{
	m->brs = true;
	kv *e = find(c, "bus", "brs");
	if (!e)
		return HS_OK;
	if (strcmp(e->value, "on") && strcmp(e->value, "off"))
		return hs_fail(err, HS_ERR_INVALID, "%s:%d: [bus] brs = %s: must be on or off",
			       m->path, e->line, e->value);
	m->brs = !strcmp(e->value, "on");
	return HS_OK;
}

static hs_status parse_tx(hs_can_map *m, keys *c, const char *sec, int sec_line, hs_err *err)
{
	if (m->n_tx == HS_CAN_MAX_TX)
		return hs_fail(err, HS_ERR_PARSE, "%s:%d: more than %d [frame] sections", m->path,
			       sec_line, HS_CAN_MAX_TX);
	hs_can_tx *t = &m->tx[m->n_tx];
	memset(t, 0, sizeof *t);
	t->line = sec_line;
	const char *name = sec + 6;
	if (!(t->msg = hs_dbc_message_by_name(&m->dbc, name)))
		return hs_fail(err, HS_ERR_INVALID, "%s:%d: [%s]: no frame %s in %s", m->path,
			       sec_line, sec, name, m->dbc.path);
	if (t->msg == m->cmd)
		return hs_fail(err, HS_ERR_INVALID, "%s:%d: [%s]: that is the command frame",
			       m->path, sec_line, sec);
	kv *p = find(c, sec, "period_ms");
	double ms = t->msg->cycle_ms;
	if (p) {
		char *end;
		ms = strtod(p->value, &end);
		if (end == p->value || *end || !(ms >= 0.1 && ms <= 10000))
			return hs_fail(err, HS_ERR_INVALID,
				       "%s:%d: [%s] period_ms = %s: must be 0.1..10000", m->path,
				       p->line, sec, p->value);
	} else if (ms <= 0) {
		return hs_fail(err, HS_ERR_INVALID,
			       "%s:%d: [%s]: no period_ms and no GenMsgCycleTime for %s in %s",
			       m->path, sec_line, sec, name, m->dbc.path);
	}
	t->period_s = ms * 1e-3;
	for (size_t k = 0; k < t->msg->n_signals; k++) {
		const hs_dbc_signal *sg = &t->msg->signal[k];
		if (!sg->fits || sg->multiplexed) {
			(sg->fits ? multiplexed : unfit)(m, t->msg, sg, sec_line, err);
			return HS_ERR_INVALID;
		}
	}
	const hs_dbc_signal *oa, *ob;
	unsigned bit;
	if (hs_dbc_first_overlap(t->msg, &oa, &ob, &bit))
		return hs_fail(err, HS_ERR_INVALID,
			       "%s:%d: [%s]: %s's signals %s and %s overlap at bit %u (%s lines %d "
			       "and %d): hilsim writes every signal of a frame it sends",
			       m->path, sec_line, sec, name, oa->name, ob->name, bit, m->dbc.path,
			       oa->line, ob->line);
	if (parse_data_id(m, c, sec, t->msg, &t->e2e, err))
		return HS_ERR_INVALID;
	for (size_t s = 0; s < t->msg->n_signals; s++) {
		const hs_dbc_signal *sg = &t->msg->signal[s];
		kv *e = find(c, sec, sg->name);
		if (!e)
			return hs_fail(
			    err, HS_ERR_INVALID,
			    "%s:%d: [%s]: signal %s is not mapped (give %s = QUANTITY, or "
			    "zero)",
			    m->path, sec_line, sec, sg->name, sg->name);
		char q[sizeof e->value];
		unsigned axis = 0;
		snprintf(q, sizeof q, "%s", e->value);
		char *colon = strchr(q, ':');
		if (colon) {
			*colon = '\0';
			char *end;
			unsigned long a = strtoul(colon + 1, &end, 10);
			if (end == colon + 1 || *end || a >= m->n_axes)
				return hs_fail(err, HS_ERR_INVALID,
					       "%s:%d: [%s] %s = %s: axis must be 0..%u", m->path,
					       e->line, sec, e->key, e->value, m->n_axes - 1);
			axis = (unsigned)a;
		}
		int k = 0;
		while (k < HS_CQ_COUNT && strcmp(qty_names[k], q))
			k++;
		if (k == HS_CQ_COUNT)
			return hs_fail(
			    err, HS_ERR_INVALID,
			    "%s:%d: [%s] %s = %s: unknown quantity (counts, speed_rad_s, "
			    "speed_rpm, current_A, voltage_V, status, alive, crc8, zero)",
			    m->path, e->line, sec, e->key, e->value);
		if (t->n_fields == HS_CAN_MAX_FIELDS)
			return hs_fail(err, HS_ERR_INVALID, "%s:%d: [%s]: over %d signals", m->path,
				       e->line, sec, HS_CAN_MAX_FIELDS);
		t->field[t->n_fields++] = (hs_can_field){sg, (hs_can_qty)k, axis};
		if (k == HS_CQ_ALIVE) {
			if (t->e2e.alive)
				return hs_fail(err, HS_ERR_INVALID,
					       "%s:%d: [%s]: two alive signals", m->path, e->line,
					       sec);
			t->e2e.alive = sg;
		}
		if (k == HS_CQ_CRC8) {
			if (t->e2e.crc || sg->length != 8)
				return hs_fail(err, HS_ERR_INVALID, "%s:%d: [%s] %s = crc8: %s",
					       m->path, e->line, sec, e->key,
					       t->e2e.crc ? "two CRC signals" : "needs 8 bits");
			t->e2e.crc = sg;
		}
	}
	if (!!t->e2e.alive != !!t->e2e.crc)
		return hs_fail(err, HS_ERR_INVALID, "%s:%d: [%s]: E2E needs alive and crc8 both",
			       m->path, sec_line, sec);
	m->fd |= t->msg->dlc > 8;
	m->n_tx++;
	return HS_OK;
}

hs_status hs_can_map_load(const char *map_path, const char *dbc_path, hs_can_map *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	snprintf(out->path, sizeof out->path, "%s", map_path);
	hs_status st = hs_dbc_load_file(dbc_path, &out->dbc, err);
	if (st)
		return st;
	keys c = {0};
	st = hs_ini_parse_file(map_path, hs_ini_table_add, &c, err);
	if (!st)
		st = parse_command(out, &c, err);
	if (!st)
		st = parse_bus(out, &c, err);
	for (int k = 0; !st && k < c.n; k++) {
		const char *sec = c.kv[k].section;
		if (c.kv[k].key[0])
			continue; /* section headers only */
		if (!strncmp(sec, "frame ", 6))
			st = parse_tx(out, &c, sec, c.kv[k].line, err);
		else if (strcmp(sec, "command") && strcmp(sec, "bus"))
			st = hs_fail(err, HS_ERR_PARSE,
				     "%s:%d: [%s]: unknown section (expected [command], [frame "
				     "NAME] or [bus])",
				     map_path, c.kv[k].line, sec);
	}
	if (!st && !out->n_tx)
		st = hs_fail(err, HS_ERR_PARSE, "%s: no [frame NAME]: hilsim would send nothing",
			     map_path);
	for (int k = 0; !st && k < c.n; k++)
		if (!c.kv[k].used)
			st =
			    hs_fail(err, HS_ERR_PARSE, "%s:%d: [%s] %s = %s: unknown key", map_path,
				    c.kv[k].line, c.kv[k].section, c.kv[k].key, c.kv[k].value);
	out->fd |= out->cmd && out->cmd->dlc > 8;
	hs_ini_table_free(&c);
	if (st)
		hs_can_map_free(out);
	return st;
}

void hs_can_map_free(hs_can_map *m)
{
	hs_dbc_free(&m->dbc);
	m->cmd = NULL;
	m->n_tx = 0;
}
