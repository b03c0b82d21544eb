/* Session records: the writer (the header, the entries, the CRC), the
 * reader and the replay. */
#include <ctype.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "../config/hs_motor_keys.h"
#include "../rt/hs_ring.h"
#include "../util/hs_parse.h"
#include "hilsim/crc32.h"
#include "hilsim/record.h"

/* one X per motor parameter, laid out by hand */
/* clang-format off */
#define PARAMS(X)                                                                                  \
	X(R_ohm) X(L_H) X(Kt_Nm_per_A) X(Ke_V_s_per_rad) X(Vbat_V) X(J_kg_m2)                      \
	X(b_Nm_s_per_rad) X(tau_coulomb_Nm) X(gear_ratio)
/* clang-format on */

/* The header, one line at a time, each into the running CRC. */
static hs_status put_line(FILE *f, uint32_t *crc, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static hs_status put_line(FILE *f, uint32_t *crc, const char *fmt, ...)
{
	char line[256];
	va_list ap;
	va_start(ap, fmt);
	int n = vsnprintf(line, sizeof line, fmt, ap);
	va_end(ap);
	if (n < 0 || (size_t)n >= sizeof line)
		return HS_ERR_INVALID;
	*crc = hs_crc32_sw(*crc, (const uint8_t *)line, (size_t)n);
	return fputs(line, f) < 0 ? HS_ERR_IO : HS_OK;
}

/* The motor keys a record carries only when in use, by number through the
 * key table's rules ("#! key=%a"): the [thermal] and [driver] sections
 * and the Stribeck speed. Older records have none of them. */
static bool optional_key(size_t k)
{
	const hs_motor_key *d = &hs_motor_keys[k];
	return !strcmp(d->section, "thermal") || !strcmp(d->section, "driver") ||
	       !strcmp(d->key, "stribeck_speed_rad_s");
}

static bool optional_key_used(const hs_motor_params *m, size_t k)
{
	const char *section = hs_motor_keys[k].section;
	if (!strcmp(section, "thermal"))
		return hs_motor_has_thermal(m);
	if (!strcmp(section, "driver"))
		return hs_motor_has_driver(m);
	return hs_motor_key_get(m, k) != 0.0;
}

static hs_status write_header(FILE *f, const hs_hil_cfg *c, const hs_record_meta *m, uint32_t *crc)
{
	hs_status st = HS_OK;
	*crc = 0;
	st |= put_line(f, crc, "#! version=%d\n",
		       m->live ? HS_RECORD_VERSION_LIVE : HS_RECORD_VERSION);
	if (m->live)
		st |= put_line(f, crc, "#! live_seed=%" PRIu64 "\n", m->live_seed);
	st |= put_line(f, crc, "#! axes=%u\n", c->n_axes);
	st |= put_line(f, crc, "#! solver=%s\n", hs_solver_name(c->solver));
	st |= put_line(f, crc, "#! dt_s=%a\n", c->dt_s);
	st |= put_line(f, crc, "#! watchdog_periods=%" PRIu32 "\n", c->watchdog_periods);
	st |= put_line(f, crc, "#! watchdog_zero=%d\n", c->watchdog_zero ? 1 : 0);
	st |= put_line(f, crc, "#! load_Nm=%a\n", c->load_Nm);
#define W(k) st |= put_line(f, crc, "#! " #k "=%a\n", c->motor.k);
	PARAMS(W)
#undef W
	st |= put_line(f, crc, "#! cpr=%u\n", (unsigned)c->motor.cpr);
	st |= put_line(f, crc, "#! counter_bits=%u\n", c->motor.counter_bits);
	st |= put_line(f, crc, "#! duty_mode=%s\n", hs_duty_mode_name(c->motor.duty_mode));
	if (c->motor.tau_static_Nm > 0.0) /* optional: older records have none */
		st |= put_line(f, crc, "#! tau_static_Nm=%a\n", c->motor.tau_static_Nm);
	for (size_t k = 0; k < hs_motor_n_keys; k++) /* optional too: written when in use */
		if (optional_key(k) && optional_key_used(&c->motor, k))
			st |= put_line(f, crc, "#! %s=%a\n", hs_motor_keys[k].key,
				       hs_motor_key_get(&c->motor, k));
	if (m->plant_fmu) {
		st |= put_line(f, crc, "#! plant=%s\n", m->plant_fmu);
		st |= put_line(f, crc, "#! plant_map=%s\n", m->plant_map);
		for (size_t k = 0; k < m->n_plant_sets; k++)
			st |= put_line(f, crc, "#! plant_set=%s\n", m->plant_sets[k]);
	}
	return st || ferror(f) ? HS_ERR_IO : HS_OK;
}

/* ---- the writer ---- */

enum { REC_CMD, REC_SKIP, REC_FLAGS, REC_CTL };

typedef struct rec_entry {
	uint8_t kind;     /* REC_* */
	uint64_t cycle;   /* the cycle that received it; for a skip, the first skipped;
			     for a control, the plant step it came before */
	uint64_t skip_to; /* REC_SKIP: cycles cycle..skip_to were skipped */
	unsigned flags;   /* REC_FLAGS: the engine's HS_PUB_* for that cycle */
	union {
		struct { /* REC_CMD: what the record keeps of the command, its duty role */
			uint32_t seq;
			int64_t t_ns;
			unsigned n_axes;
			double duty[HS_PROTO_MAX_AXES];
		} cmd;
		char text[HS_HIL_CTL_TEXT]; /* REC_CTL */
	} u;
} rec_entry;

struct hs_recorder {
	FILE *f;
	hs_ring ring; /* the cycle's thread to the drainer's */
	uint32_t crc; /* of the record so far (the drainer's thread) */
};

hs_status hs_recorder_new(FILE *f, const hs_hil_cfg *cfg, const hs_record_meta *meta,
			  hs_recorder **out, hs_err *err)
{
	*out = NULL;
	hs_record_meta none = {0};
	hs_recorder *r = calloc(1, sizeof *r);
	if (!r)
		return hs_fail(err, HS_ERR_NOMEM, "--record: out of memory");
	r->f = f;
	hs_status st = hs_ring_init(&r->ring, 1 << 15, sizeof(rec_entry), err);
	if (st) {
		free(r);
		return st;
	}
	if (write_header(f, cfg, meta ? meta : &none, &r->crc)) {
		hs_recorder_free(r);
		return hs_fail(err, HS_ERR_IO, "--record: cannot write the header: %s",
			       strerror(errno));
	}
	*out = r;
	return HS_OK;
}

void hs_recorder_free(hs_recorder *r)
{
	if (!r)
		return;
	hs_ring_deinit(&r->ring);
	free(r);
}

static void rec_cmd(void *ctx, uint64_t cycle, const hs_hil_cmd *c)
{
	hs_recorder *r = ctx;
	rec_entry e = {.kind = REC_CMD, .cycle = cycle};
	e.u.cmd.seq = c->seq;
	e.u.cmd.t_ns = c->t_ns;
	e.u.cmd.n_axes = hs_hil_cmd_duties(c, e.u.cmd.duty);
	hs_ring_push(&r->ring, &e);
}

static void rec_skip(void *ctx, uint64_t first, uint64_t last)
{
	hs_recorder *r = ctx;
	rec_entry e = {.kind = REC_SKIP, .cycle = first, .skip_to = last};
	hs_ring_push(&r->ring, &e);
}

static void rec_flags(void *ctx, uint64_t cycle, unsigned pub_flags)
{
	hs_recorder *r = ctx;
	rec_entry e = {.kind = REC_FLAGS, .cycle = cycle, .flags = pub_flags};
	hs_ring_push(&r->ring, &e);
}

/* Printable and short enough, or not recorded. */
static bool rec_ctl(void *ctx, uint64_t step, const char *text)
{
	hs_recorder *r = ctx;
	rec_entry e = {.kind = REC_CTL, .cycle = step};
	size_t n = 0;
	for (; text[n]; n++) {
		if (n == HS_HIL_CTL_TEXT - 1 || text[n] < ' ' || text[n] > '~')
			return false;
		e.u.text[n] = text[n];
	}
	e.u.text[n] = '\0';
	return hs_ring_push(&r->ring, &e);
}

static uint64_t rec_dropped(const void *ctx)
{
	return hs_recorder_dropped(ctx);
}

static void rec_drain(void *ctx)
{
	hs_recorder_drain(ctx);
}

hs_hil_record_sink hs_recorder_sink(hs_recorder *r)
{
	return (hs_hil_record_sink){.cmd = rec_cmd,
				    .skipped = rec_skip,
				    .flags = rec_flags,
				    .ctl = rec_ctl,
				    .dropped = rec_dropped,
				    .drain = rec_drain,
				    .ctx = r};
}

uint64_t hs_recorder_dropped(const hs_recorder *r)
{
	return hs_ring_dropped(&r->ring);
}

/* One record line into the file and the running CRC. A line is at most
 * 20 + 20 + 10 + 16 duties of 26 bytes. */
static void rec_put(hs_recorder *r, const char *line, int n)
{
	r->crc = hs_crc32_sw(r->crc, (const uint8_t *)line, (size_t)n);
	fwrite(line, 1, (size_t)n, r->f);
}

size_t hs_recorder_drain(hs_recorder *r)
{
	rec_entry e;
	size_t n = 0;
	char line[640];
	while (hs_ring_pop(&r->ring, &e)) {
		int l;
		switch (e.kind) {
		case REC_SKIP:
			l = snprintf(line, sizeof line, "skip,%" PRIu64 ",%" PRIu64 "\n", e.cycle,
				     e.skip_to);
			break;
		case REC_FLAGS:
			l = snprintf(line, sizeof line, "flags,%" PRIu64 ",%u\n", e.cycle, e.flags);
			break;
		case REC_CTL:
			l = snprintf(line, sizeof line, "ctl,%" PRIu64 ",%s\n", e.cycle, e.u.text);
			break;
		default: {
			/* the duty role, one per axis (the only role the cycle
			 * applies; a new one extends this line) */
			l = snprintf(line, sizeof line, "%" PRIu64 ",%lld,%" PRIu32, e.cycle,
				     (long long)e.u.cmd.t_ns, e.u.cmd.seq);
			for (unsigned k = 0; k < e.u.cmd.n_axes; k++)
				l += snprintf(line + l, sizeof line - (size_t)l, ",%a",
					      e.u.cmd.duty[k]);
			l += snprintf(line + l, sizeof line - (size_t)l, "\n");
			n++;
		}
		}
		rec_put(r, line, l);
	}
	return n;
}

void hs_recorder_finish(hs_recorder *r, uint64_t steps)
{
	hs_recorder_drain(r);
	fprintf(r->f, "end,%" PRIu64 ",%" PRIu64 ",%08" PRIx32 "\n", steps,
		hs_ring_dropped(&r->ring), r->crc);
	fflush(r->f);
}

/* ---- the reader: every field parsed to its end and range-checked ---- */

/* A whole number with no sign, up to max, ending at a ',' or the end. */
static bool field_u64(const char **p, uint64_t max, uint64_t *out)
{
	const char *s = *p;
	if (*s < '0' || *s > '9')
		return false;
	uint64_t v = 0;
	for (; *s >= '0' && *s <= '9'; s++) {
		unsigned d = (unsigned)(*s - '0');
		if (v > (max - d) / 10)
			return false;
		v = v * 10 + d;
	}
	if (*s != ',' && *s != '\0')
		return false;
	*out = v;
	*p = s;
	return true;
}

/* A finite number (C99 hex or decimal) ending at a ',' or the end. */
static bool field_double(const char **p, double *out)
{
	char *end;
	errno = 0;
	double v = strtod(*p, &end);
	if (end == *p || (*end != ',' && *end != '\0') || !isfinite(v) ||
	    isspace((unsigned char)**p))
		return false;
	*out = v;
	*p = end;
	return true;
}

static bool comma(const char **p)
{
	if (**p != ',')
		return false;
	(*p)++;
	return true;
}

enum {
	K_VERSION,
	K_AXES,
	K_SOLVER,
	K_DT,
	K_WD,
	K_WDZ,
	K_LOAD,
#define E(k) K_##k,
	PARAMS(E)
#undef E
	    K_CPR,
	K_BITS,
	K_MODE,
	K_COUNT
};

static const char *const key_names[K_COUNT] = {"version",
					       "axes",
					       "solver",
					       "dt_s",
					       "watchdog_periods",
					       "watchdog_zero",
					       "load_Nm",
#define N(k) #k,
					       PARAMS(N)
#undef N
						   "cpr",
					       "counter_bits",
					       "duty_mode"};

/* One "#! key=value" line; returns the key's index or -1. */
static hs_status header_key(hs_record *r, const char *k, const char *v, int *version, int *key,
			    const char **why)
{
	hs_hil_cfg *c = &r->cfg;
	int idx = 0;
	while (idx < K_COUNT && strcmp(k, key_names[idx]))
		idx++;
	*key = idx;
	*why = "unknown key";
	if (idx == K_COUNT)
		return HS_ERR_PARSE;
	uint64_t u;
	double d;
	const char *p = v;
	*why = "not a whole number in range";
	switch (idx) {
	case K_VERSION:
		if (!field_u64(&p, 99, &u) || *p || u < 1 || u > HS_RECORD_VERSION_LIVE)
			return *why = "must be 1, 2 or 3", HS_ERR_PARSE;
		*version = (int)u;
		return HS_OK;
	case K_AXES:
		if (!field_u64(&p, HS_PROTO_MAX_AXES, &u) || *p || u < 1)
			return *why = "must be 1..16", HS_ERR_PARSE;
		c->n_axes = (unsigned)u;
		return HS_OK;
	case K_SOLVER:
		*why = "not zoh, backward-euler or euler";
		return hs_solver_from_name(v, &c->solver) ? HS_ERR_PARSE : HS_OK;
	case K_WD:
		if (!field_u64(&p, UINT32_MAX, &u) || *p)
			return HS_ERR_PARSE;
		c->watchdog_periods = (uint32_t)u;
		return HS_OK;
	case K_WDZ:
		if (!field_u64(&p, 1, &u) || *p)
			return *why = "must be 0 or 1", HS_ERR_PARSE;
		c->watchdog_zero = u == 1;
		return HS_OK;
	case K_CPR:
		if (!field_u64(&p, UINT32_MAX, &u) || *p || u == 0)
			return HS_ERR_PARSE;
		c->motor.cpr = (uint32_t)u;
		return HS_OK;
	case K_BITS:
		if (!field_u64(&p, 64, &u) || *p)
			return HS_ERR_PARSE;
		c->motor.counter_bits = (unsigned)u;
		return HS_OK;
	case K_MODE:
		*why = "not unipolar or bipolar";
		return hs_duty_mode_from_name(v, &c->motor.duty_mode) ? HS_ERR_PARSE : HS_OK;
	default: break;
	}
	*why = "not a finite number";
	if (!field_double(&p, &d) || *p)
		return HS_ERR_PARSE;
	if (idx == K_DT) {
		if (!(d >= 1e-9 && d <= 10.0))
			return *why = "must be 1e-9 .. 10 s", HS_ERR_PARSE;
		c->dt_s = d;
		return HS_OK;
	}
	if (idx == K_LOAD) {
		c->load_Nm = d;
		return HS_OK;
	}
#define S(k)                                                                                       \
	if (idx == K_##k) {                                                                        \
		c->motor.k = d;                                                                    \
		return HS_OK;                                                                      \
	}
	PARAMS(S)
#undef S
	return HS_ERR_PARSE;
}

static bool grow(void **arr, size_t *cap, size_t n, size_t size)
{
	if (n < *cap)
		return true;
	size_t c = *cap ? 2 * *cap : 256;
	void *p = realloc(*arr, c * size);
	if (!p)
		return false;
	*arr = p;
	*cap = c;
	return true;
}

hs_status hs_record_read(const char *path, hs_record *r, hs_err *err)
{
	memset(r, 0, sizeof *r);
	hs_hil_cfg_defaults(&r->cfg);
	r->cfg.trace_every = 1;
	char *text;
	hs_status st = hs_read_file(path, &text, err);
	if (st)
		return st;
	size_t len = strlen(text), cap_c = 0, cap_s = 0, cap_f = 0, cap_k = 0;
	snprintf(r->path, sizeof r->path, "%s", path);
	int version = 0, ln = 0;
	bool seen[K_COUNT] = {false}, ended = false;
	uint64_t last_cycle = 0;
	bool any_cycle = false;
	const char *why = NULL;
	uint32_t crc_so_far = 0;
	char *line = text;
	while (!st && line < text + len) {
		ln++;
		char *nl = strchr(line, '\n');
		if (!nl) {
			st = hs_fail(err, HS_ERR_PARSE,
				     "%s:%d: the last line has no end: the record was "
				     "cut short",
				     path, ln);
			break;
		}
		uint32_t crc_before = crc_so_far; /* of every byte before this line */
		crc_so_far =
		    hs_crc32_sw(crc_so_far, (const uint8_t *)line, (size_t)(nl - line) + 1);
		*nl = '\0';
		const char *p = line;
		if (ended) {
			st = hs_fail(err, HS_ERR_PARSE, "%s:%d: a line after the end line", path,
				     ln);
		} else if (strncmp(p, "#!", 2) == 0) {
			char *k = line + 2;
			if (*k == ' ')
				k++; /* "#! key=value" */
			char *eq = strchr(k, '=');
			int key;
			size_t ki;
			if (any_cycle || r->n_skips) {
				st = hs_fail(err, HS_ERR_PARSE,
					     "%s:%d: a header line after the commands", path, ln);
			} else if (!eq) {
				st = hs_fail(err, HS_ERR_PARSE, "%s:%d: expected '#! key=value'",
					     path, ln);
			} else if ((*eq = '\0', !strcmp(k, "plant") || !strcmp(k, "plant_map"))) {
				/* the FMU plant the session ran on */
				char *dst = k[5] ? r->plant_map : r->plant;
				if (dst[0])
					st = hs_fail(err, HS_ERR_PARSE, "%s:%d: %s given twice",
						     path, ln, k);
				else if (strlen(eq + 1) >= sizeof r->plant || !eq[1])
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: %s: empty or too long", path, ln, k);
				else
					strcpy(dst, eq + 1);
			} else if (!strcmp(k, "tau_static_Nm")) {
				const char *q = eq + 1;
				double d;
				if (!field_double(&q, &d) || *q || !(d >= 0.0))
					st = hs_fail(
					    err, HS_ERR_PARSE,
					    "%s:%d: tau_static_Nm = '%s': not a number >= 0", path,
					    ln, eq + 1);
				else
					r->cfg.motor.tau_static_Nm = d;
			} else if ((ki = hs_motor_key_find(k)) < hs_motor_n_keys &&
				   optional_key(ki)) {
				const char *q = eq + 1;
				double d;
				hs_err e2 = {"not a number"};
				if (!field_double(&q, &d) || *q ||
				    hs_motor_key_set(&r->cfg.motor, ki, d, &e2))
					st = hs_fail(err, HS_ERR_PARSE, "%s:%d: %s = '%s': %s",
						     path, ln, k, eq + 1, e2.msg);
			} else if (!strcmp(k, "live_seed")) {
				const char *q = eq + 1;
				if (r->live || !field_u64(&q, UINT64_MAX, &r->live_seed) || *q)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: live_seed = '%s': given twice, or not "
						     "a whole number",
						     path, ln, eq + 1);
				r->live = true;
			} else if (!strcmp(k, "plant_set")) {
				if (r->n_plant_sets == 64 || strlen(eq + 1) >= 256)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: plant_set: more than 64, or longer "
						     "than 255",
						     path, ln);
				else
					strcpy(r->plant_set[r->n_plant_sets++], eq + 1);
			} else {
				if (header_key(r, k, eq + 1, &version, &key, &why))
					st = hs_fail(err, HS_ERR_PARSE, "%s:%d: %s = '%s': %s",
						     path, ln, k, eq + 1, why);
				else if (seen[key])
					st = hs_fail(err, HS_ERR_PARSE, "%s:%d: %s given twice",
						     path, ln, k);
				else
					seen[key] = true;
			}
		} else if (p[0] == '\0' || p[0] == '#') {
			/* blank lines and comments are allowed */
		} else {
			for (int k = 0; !st && k < K_COUNT; k++)
				if (!seen[k])
					st =
					    hs_fail(err, HS_ERR_PARSE, "%s:%d: the header lacks %s",
						    path, ln, key_names[k]);
			if (st)
				break;
			if (strncmp(p, "end,", 4) == 0) {
				p += 4;
				uint64_t crc = 0;
				bool ok = field_u64(&p, HS_RECORD_MAX_STEPS, &r->steps) &&
					  comma(&p) && field_u64(&p, UINT64_MAX, &r->lost);
				if (ok && version >= 2) {
					char *end;
					ok = comma(&p) && strlen(p) == 8 &&
					     strspn(p, "0123456789abcdef") == 8;
					crc = ok ? strtoull(p, &end, 16) : 0;
					p += ok ? 8 : 0;
				}
				if (!ok || *p)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: expected end,STEPS,LOST%s (STEPS at "
						     "most %" PRIu64 ")",
						     path, ln, version >= 2 ? ",CRC32" : "",
						     (uint64_t)HS_RECORD_MAX_STEPS);
				else if (version >= 2 && crc_before != crc)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: CRC-32 %08" PRIx64
						     " does not match the record's "
						     "bytes (%08" PRIx32
						     "): the file was changed or damaged",
						     path, ln, crc, crc_before);
				else if (any_cycle && r->steps == 0)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: 0 steps, but commands", path, ln);
				ended = true;
			} else if (strncmp(p, "ctl,", 4) == 0) {
				p += 4;
				hs_record_ctl c = {.line = ln};
				size_t n = 0;
				bool ok = field_u64(&p, HS_RECORD_MAX_STEPS, &c.step) && comma(&p);
				for (; ok && p[n]; n++)
					ok = n < sizeof c.text - 1 && p[n] >= ' ' && p[n] <= '~';
				if (!ok || n == 0)
					st = hs_fail(
					    err, HS_ERR_PARSE,
					    "%s:%d: expected ctl,STEP,TEXT (TEXT printable, "
					    "1..%d bytes)",
					    path, ln, HS_HIL_CTL_TEXT - 1);
				else if (version < HS_RECORD_VERSION_LIVE || !r->live)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: a live control in a record of version "
						     "%d without live_seed",
						     path, ln, version);
				else if (r->n_ctls && c.step < r->ctls[r->n_ctls - 1].step)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: control for step %" PRIu64
						     " after step %" PRIu64 ": out of order",
						     path, ln, c.step, r->ctls[r->n_ctls - 1].step);
				else if (!grow((void **)&r->ctls, &cap_k, r->n_ctls,
					       sizeof *r->ctls))
					st = hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
				else {
					memcpy(c.text, p, n);
					c.text[n] = '\0';
					r->ctls[r->n_ctls++] = c;
				}
			} else if (strncmp(p, "flags,", 6) == 0) {
				p += 6;
				hs_record_flags fl;
				uint64_t bits;
				if (!field_u64(&p, HS_RECORD_MAX_STEPS, &fl.cycle) || !comma(&p) ||
				    !field_u64(&p, 7, &bits) || *p || bits == 0)
					st = hs_fail(
					    err, HS_ERR_PARSE,
					    "%s:%d: expected flags,CYCLE,BITS with BITS 1..7", path,
					    ln);
				else if (any_cycle && fl.cycle < last_cycle)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: flags for cycle %" PRIu64
						     " after cycle %" PRIu64 ": out of order",
						     path, ln, fl.cycle, last_cycle);
				else if (r->n_flags && r->flags[r->n_flags - 1].cycle == fl.cycle)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: flags for cycle %" PRIu64 " twice",
						     path, ln, fl.cycle);
				else if (!grow((void **)&r->flags, &cap_f, r->n_flags,
					       sizeof *r->flags))
					st = hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
				else {
					fl.flags = (unsigned)bits;
					r->flags[r->n_flags++] = fl;
					last_cycle = fl.cycle;
					any_cycle = true;
				}
			} else if (strncmp(p, "skip,", 5) == 0) {
				p += 5;
				hs_record_skip sk;
				if (!field_u64(&p, HS_RECORD_MAX_STEPS, &sk.from) || !comma(&p) ||
				    !field_u64(&p, HS_RECORD_MAX_STEPS, &sk.to) || *p ||
				    sk.to < sk.from)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: expected skip,FROM,TO with FROM <= TO",
						     path, ln);
				else if (any_cycle && sk.from <= last_cycle)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: skip from cycle %" PRIu64
						     " is not after cycle %" PRIu64,
						     path, ln, sk.from, last_cycle);
				else if (!grow((void **)&r->skips, &cap_s, r->n_skips,
					       sizeof *r->skips))
					st = hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
				else {
					r->skips[r->n_skips++] = sk;
					last_cycle = sk.to;
					any_cycle = true;
				}
			} else {
				hs_record_cmd c;
				memset(&c, 0, sizeof c);
				uint64_t t, seq;
				bool ok = field_u64(&p, HS_RECORD_MAX_STEPS, &c.cycle) &&
					  comma(&p) && field_u64(&p, INT64_MAX, &t) && comma(&p) &&
					  field_u64(&p, UINT32_MAX, &seq);
				double duty[HS_PROTO_MAX_AXES];
				unsigned na = 0;
				while (ok && *p == ',' && na < HS_PROTO_MAX_AXES) {
					p++;
					ok = field_double(&p, &duty[na++]);
				}
				hs_hil_cmd_set_duties(&c.cmd, duty, na);
				c.cmd.t_ns = (int64_t)t;
				c.cmd.seq = (uint32_t)seq;
				if (!ok || *p)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: expected CYCLE,T_NS,SEQ,DUTY... "
						     "(whole numbers, "
						     "finite duties)",
						     path, ln);
				else if (na != r->cfg.n_axes)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: %u duties, the session has %u axes",
						     path, ln, na, r->cfg.n_axes);
				else if (any_cycle && c.cycle < last_cycle)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: cycle %" PRIu64
						     " comes after cycle %" PRIu64 ": out of order",
						     path, ln, c.cycle, last_cycle);
				else if (r->n_skips && c.cycle <= r->skips[r->n_skips - 1].to)
					st = hs_fail(err, HS_ERR_PARSE,
						     "%s:%d: a command in a skipped cycle", path,
						     ln);
				else if (!grow((void **)&r->cmds, &cap_c, r->n_cmds,
					       sizeof *r->cmds))
					st = hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
				else {
					r->cmds[r->n_cmds++] = c;
					last_cycle = c.cycle;
					any_cycle = true;
				}
			}
		}
		line = nl + 1;
	}
	free(text);
	if (!st && !ended)
		st = hs_fail(err, HS_ERR_PARSE, "%s: no end line: the recording was cut short",
			     path);
	if (!st && r->lost)
		st = hs_fail(err, HS_ERR_PARSE,
			     "%s: %" PRIu64 " commands were lost while recording", path, r->lost);
	if (!st) {
		hs_err e;
		if (hs_motor_params_check_ranges(&r->cfg.motor, &e))
			st = hs_fail(err, HS_ERR_PARSE, "%s: motor: %s", path, e.msg);
	}
	r->version = version;
	if (st)
		hs_record_free(r);
	return st;
}

void hs_record_free(hs_record *r)
{
	free(r->cmds);
	free(r->skips);
	free(r->flags);
	free(r->ctls);
	r->ctls = NULL;
	r->cmds = NULL;
	r->skips = NULL;
	r->flags = NULL;
}

static bool rec_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	(void)frames_left;
	hs_record_source *rs = ctx;
	if (rs->next_cmd >= rs->r->n_cmds || rs->r->cmds[rs->next_cmd].cycle > cycle)
		return false;
	*out = rs->r->cmds[rs->next_cmd++].cmd;
	return true;
}

static bool rec_skipped(void *ctx, uint64_t cycle)
{
	hs_record_source *rs = ctx;
	const hs_record *r = rs->r;
	while (rs->next_skip < r->n_skips && r->skips[rs->next_skip].to < cycle)
		rs->next_skip++;
	return rs->next_skip < r->n_skips && cycle >= r->skips[rs->next_skip].from;
}

static unsigned rec_pub_flags(void *ctx, uint64_t cycle)
{
	hs_record_source *rs = ctx;
	const hs_record *r = rs->r;
	while (rs->next_flags < r->n_flags && r->flags[rs->next_flags].cycle < cycle)
		rs->next_flags++;
	return rs->next_flags < r->n_flags && r->flags[rs->next_flags].cycle == cycle
		   ? r->flags[rs->next_flags].flags
		   : 0;
}

void hs_record_source_init(hs_record_source *rs, const hs_record *r)
{
	*rs = (hs_record_source){.r = r};
}

hs_cmd_source hs_record_source_ops(hs_record_source *rs)
{
	return (hs_cmd_source){
	    .next = rec_next, .skipped = rec_skipped, .pub_flags = rec_pub_flags, .ctx = rs};
}
