/* DBC files: a small tokenizer with line numbers, one reader per statement
 * of the subset, and the signal packing (see hilsim/dbc.h). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/dbc.h"

/* ---- tokens ---- */

typedef enum { T_END, T_IDENT, T_NUM, T_STR, T_PUNCT } tkind;

typedef struct tok {
	tkind kind;
	int line;
	const char *p; /* into the text */
	size_t len;
	double num;
	char punct;
} tok;

typedef struct lexer {
	const char *name, *s;
	int line;
	tok cur;
	hs_err *err;
} lexer;

static bool is_ident(char c)
{
	return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
	       c == '_';
}

static bool is_digit(char c)
{
	return c >= '0' && c <= '9';
}

/* Reads the next token into x->cur; false with err set on a bad one. */
static bool advance(lexer *x)
{
	const char *s = x->s;
	for (;;) {
		while (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n') {
			if (*s == '\n')
				x->line++;
			s++;
		}
		if (s[0] == '/' && s[1] == '/') { /* a comment line */
			while (*s && *s != '\n')
				s++;
			continue;
		}
		break;
	}
	tok *t = &x->cur;
	memset(t, 0, sizeof *t);
	t->line = x->line;
	t->p = s;
	if (!*s) {
		t->kind = T_END;
	} else if (*s == '"') {
		const char *e = s + 1;
		while (*e && *e != '"') {
			if (*e == '\\' && e[1] && e[1] != '\n')
				e++; /* an escaped character (\" inside a comment) */
			if (*e == '\n')
				x->line++;
			e++;
		}
		if (!*e) {
			hs_fail(x->err, HS_ERR_PARSE, "%s:%d: a string that never ends", x->name,
				t->line);
			return false;
		}
		t->kind = T_STR;
		t->p = s + 1;
		t->len = (size_t)(e - s - 1);
		s = e + 1;
	} else if (is_digit(*s) || ((*s == '-' || *s == '+' || *s == '.') &&
				    (is_digit(s[1]) || (s[1] == '.' && is_digit(s[2]))))) {
		char *end;
		errno = 0;
		t->num = strtod(s, &end);
		if (end == s || errno == ERANGE || !isfinite(t->num)) {
			hs_fail(x->err, HS_ERR_PARSE, "%s:%d: '%.20s': not a number", x->name,
				t->line, s);
			return false;
		}
		t->kind = T_NUM;
		t->len = (size_t)(end - s);
		if (is_ident(*end)) { /* a name that starts with a digit: 2WD_Speed */
			while (is_ident(*end))
				end++;
			t->kind = T_IDENT;
			t->num = 0;
			t->len = (size_t)(end - s);
		}
		s = end;
	} else if (is_ident(*s)) {
		const char *e = s;
		while (is_ident(*e))
			e++;
		t->kind = T_IDENT;
		t->len = (size_t)(e - s);
		s = e;
	} else {
		t->kind = T_PUNCT;
		t->punct = *s;
		t->len = 1;
		s++;
	}
	x->s = s;
	return true;
}

static bool tok_is(const tok *t, const char *word)
{
	return t->kind == T_IDENT && t->len == strlen(word) && !memcmp(t->p, word, t->len);
}

static bool expect_punct(lexer *x, char c, const char *what)
{
	if (x->cur.kind != T_PUNCT || x->cur.punct != c) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: %s: expected '%c', found '%.*s'", x->name,
			x->cur.line, what, c, (int)(x->cur.len ? x->cur.len : 3),
			x->cur.kind == T_END ? "end" : x->cur.p);
		return false;
	}
	return advance(x);
}

static bool expect_num(lexer *x, const char *what, double *out)
{
	if (x->cur.kind != T_NUM) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: %s: expected a number, found '%.*s'", x->name,
			x->cur.line, what, (int)(x->cur.len ? x->cur.len : 3),
			x->cur.kind == T_END ? "end" : x->cur.p);
		return false;
	}
	*out = x->cur.num;
	return advance(x);
}

static bool expect_uint(lexer *x, const char *what, double hi, uint64_t *out)
{
	int line = x->cur.line;
	double v;
	if (!expect_num(x, what, &v))
		return false;
	if (v < 0 || v > hi || v != floor(v)) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: %s = %g: must be a whole number 0..%.0f",
			x->name, line, what, v, hi);
		return false;
	}
	*out = (uint64_t)v;
	return true;
}

static bool expect_ident(lexer *x, const char *what, char *dst, size_t cap)
{
	if (x->cur.kind != T_IDENT) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: %s: expected a name, found '%.*s'", x->name,
			x->cur.line, what, (int)(x->cur.len ? x->cur.len : 3),
			x->cur.kind == T_END ? "end" : x->cur.p);
		return false;
	}
	if (x->cur.len >= cap) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: %s '%.*s': longer than %zu characters",
			x->name, x->cur.line, what, (int)x->cur.len, x->cur.p, cap - 1);
		return false;
	}
	memcpy(dst, x->cur.p, x->cur.len);
	dst[x->cur.len] = '\0';
	return advance(x);
}

static char *dup_tok(const tok *t)
{
	char *s = malloc(t->len + 1);
	if (s) {
		memcpy(s, t->p, t->len);
		s[t->len] = '\0';
	}
	return s;
}

/* The statement keywords of the DBC format: a name list (BU_'s) ends at
 * the first. */
static bool is_keyword(const tok *t)
{
	static const char *const kw[] = {"VERSION",      "NS_",
					 "BS_",          "BU_",
					 "BO_",          "SG_",
					 "CM_",          "VAL_",
					 "VAL_TABLE_",   "BA_DEF_",
					 "BA_DEF_DEF_",  "BA_",
					 "BO_TX_BU_",    "EV_",
					 "ENVVAR_DATA_", "SGTYPE_",
					 "SIG_GROUP_",   "SIG_VALTYPE_",
					 "SG_MUL_VAL_",  "BA_DEF_REL_",
					 "BA_REL_",      "BA_DEF_DEF_REL_",
					 "BU_SG_REL_",   "BU_EV_REL_",
					 "BU_BO_REL_",   "CAT_DEF_",
					 "CAT_",         "FILTER",
					 "EV_DATA_",     "SIG_TYPE_REF_"};
	for (size_t k = 0; k < sizeof kw / sizeof kw[0]; k++)
		if (tok_is(t, kw[k]))
			return true;
	return false;
}

/* Keeps a warning, "file:line: text", for the caller to show. */
static void warn(hs_dbc *d, const char *text)
{
	size_t have = d->warnings ? strlen(d->warnings) : 0, add = strlen(text);
	char *w = realloc(d->warnings, have + add + 2);
	if (!w)
		return; /* out of memory: the warning is lost, the file still loads */
	memcpy(w + have, text, add);
	w[have + add] = '\n';
	w[have + add + 1] = '\0';
	d->warnings = w;
	d->n_warnings++;
}

/* ---- the database ---- */

static hs_dbc_message *msg_by_id(hs_dbc *d, uint64_t raw_id)
{
	bool ext = (raw_id & 0x80000000u) != 0;
	uint32_t id = (uint32_t)(raw_id & 0x1FFFFFFFu);
	for (size_t k = 0; k < d->n_msgs; k++)
		if (d->msg[k].id == id && d->msg[k].extended == ext)
			return &d->msg[k];
	return NULL;
}

static hs_dbc_signal *sig_by_name(hs_dbc_message *m, const char *name)
{
	for (size_t k = 0; k < m->n_signals; k++)
		if (!strcmp(m->signal[k].name, name))
			return &m->signal[k];
	return NULL;
}

/* The bit positions (DBC numbering: byte*8 + bit) of a signal, LSB first. */
static bool signal_bits(const hs_dbc_signal *s, unsigned dlc, unsigned *pos)
{
	unsigned p = s->start_bit;
	if (s->intel) {
		for (unsigned i = 0; i < s->length; i++)
			pos[i] = p + i;
	} else { /* Motorola: start is the MSB; walk down, then on to the next byte's bit 7 */
		for (unsigned i = 0; i < s->length; i++) {
			pos[s->length - 1 - i] = p;
			if (i + 1 < s->length)
				p = (p % 8 == 0) ? p + 15 : p - 1;
		}
	}
	for (unsigned i = 0; i < s->length; i++)
		if (pos[i] >= 8 * dlc)
			return false;
	return true;
}

/* Whether two signals of a frame share a bit; the lowest in *bit. Two
 * multiplexed signals of different values never do: they are never in
 * one frame together. */
static bool overlap_bit(const hs_dbc_signal *a, const hs_dbc_signal *b, unsigned dlc, unsigned *bit)
{
	if (a->multiplexed && b->multiplexed && a->mux_value != b->mux_value)
		return false;
	unsigned pa[64], pb[64];
	signal_bits(a, dlc, pa);
	signal_bits(b, dlc, pb);
	bool any = false;
	for (unsigned i = 0; i < a->length; i++)
		for (unsigned j = 0; j < b->length; j++)
			if (pa[i] == pb[j] && (!any || pa[i] < *bit)) {
				*bit = pa[i];
				any = true;
			}
	return any;
}

bool hs_dbc_first_overlap(const hs_dbc_message *m, const hs_dbc_signal **a, const hs_dbc_signal **b,
			  unsigned *bit)
{
	for (size_t i = 0; i < m->n_signals; i++)
		for (size_t j = 0; j < i; j++)
			if (m->signal[i].fits && m->signal[j].fits &&
			    overlap_bit(&m->signal[i], &m->signal[j], m->dlc, bit)) {
				*a = &m->signal[j];
				*b = &m->signal[i];
				return true;
			}
	return false;
}

static bool parse_signal(lexer *x, hs_dbc *d, hs_dbc_message *m)
{
	int line = x->cur.line;
	hs_dbc_signal s = {.line = line};
	if (!advance(x) || !expect_ident(x, "SG_", s.name, sizeof s.name))
		return false;
	if (x->cur.kind == T_IDENT) {
		/* M: the multiplexor; mN: present when it reads N; mNM: both
		 * (extended multiplexing, its ranges in SG_MUL_VAL_) */
		const char *p = x->cur.p, *e = p + x->cur.len;
		bool ok = true;
		if (*p == 'm' && p + 1 < e && is_digit(p[1])) {
			unsigned long v = 0;
			for (p++; p < e && is_digit(*p) && v <= 0xFFFFFFFFul; p++)
				v = v * 10 + (unsigned long)(*p - '0');
			s.multiplexed = true;
			s.mux_value = (unsigned)v;
			ok = v <= 0xFFFFFFFFul;
		}
		if (p < e && *p == 'M') {
			s.multiplexor = true;
			p++;
		}
		if (!ok || p != e) {
			hs_fail(x->err, HS_ERR_PARSE,
				"%s:%d: SG_ %s %.*s: expected M, mN or mNM (the multiplexor, a "
				"multiplexed signal, or both)",
				x->name, line, s.name, (int)x->cur.len, x->cur.p);
			return false;
		}
		if (!advance(x))
			return false;
	}
	uint64_t start, len, order;
	if (!expect_punct(x, ':', "SG_") || !expect_uint(x, "start bit", 511, &start) ||
	    !expect_punct(x, '|', "SG_") || !expect_uint(x, "length", 64, &len) ||
	    !expect_punct(x, '@', "SG_"))
		return false;
	/* "@1+" may come as the number 1 then '+', or as "1" then "-" */
	if (x->cur.kind != T_NUM || (x->cur.num != 0 && x->cur.num != 1)) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: SG_ %s: byte order must be @0 or @1", x->name,
			line, s.name);
		return false;
	}
	order = (uint64_t)x->cur.num;
	if (!advance(x))
		return false;
	if (x->cur.kind != T_PUNCT || (x->cur.punct != '+' && x->cur.punct != '-')) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: SG_ %s: expected + or - after @%u", x->name,
			line, s.name, (unsigned)order);
		return false;
	}
	s.is_signed = x->cur.punct == '-';
	if (!advance(x) || !expect_punct(x, '(', "SG_ factor") ||
	    !expect_num(x, "factor", &s.factor) || !expect_punct(x, ',', "SG_ factor") ||
	    !expect_num(x, "offset", &s.offset) || !expect_punct(x, ')', "SG_ offset") ||
	    !expect_punct(x, '[', "SG_ range") || !expect_num(x, "min", &s.min) ||
	    !expect_punct(x, '|', "SG_ range") || !expect_num(x, "max", &s.max) ||
	    !expect_punct(x, ']', "SG_ range"))
		return false;
	if (x->cur.kind != T_STR) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: SG_ %s: expected the unit as \"...\"",
			x->name, line, s.name);
		return false;
	}
	snprintf(s.unit, sizeof s.unit, "%.*s", (int)x->cur.len, x->cur.p);
	if (!advance(x))
		return false;
	/* receivers: names separated by commas, to the end of the line */
	while (x->cur.kind != T_END && x->cur.line == line &&
	       (x->cur.kind == T_IDENT || (x->cur.kind == T_PUNCT && x->cur.punct == ',')))
		if (!advance(x))
			return false;
	s.start_bit = (unsigned)start;
	s.length = (unsigned)len;
	s.intel = order == 1;
	if (s.length == 0 || s.factor == 0) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: SG_ %s: %s", x->name, line, s.name,
			s.length == 0 ? "length 0" : "factor 0");
		return false;
	}
	if (s.min > s.max) { /* [0|0] is the usual "no range"; a reversed one a mistake */
		char msg[300];
		snprintf(msg, sizeof msg,
			 "%s:%d: SG_ %s: range [%.17g|%.17g]: min > max; taken as no range (the "
			 "raw range bounds it)",
			 x->name, line, s.name, s.min, s.max);
		warn(d, msg);
		s.min = s.max = 0;
	}
	unsigned pos[64];
	s.fits = signal_bits(&s, m->dlc, pos);
	if (!s.fits) {
		/* in real files too (a frame shortened, its signal not): read,
		 * and refused where a map uses it */
		char msg[400];
		snprintf(msg, sizeof msg,
			 "%s:%d: SG_ %s: %u|%u@%u does not fit the %u-byte frame %s: a map may not "
			 "use it",
			 x->name, line, s.name, s.start_bit, s.length, (unsigned)order, m->dlc,
			 m->name);
		warn(d, msg);
	}
	for (size_t k = 0; k < m->n_signals; k++) {
		if (!strcmp(m->signal[k].name, s.name)) {
			hs_fail(x->err, HS_ERR_PARSE, "%s:%d: SG_ %s: given twice in %s (line %d)",
				x->name, line, s.name, m->name, m->signal[k].line);
			return false;
		}
	}
	/* overlapping signals are in real files (two views of one field):
	 * read, with a warning; a map refuses to send such a frame */
	for (size_t k = 0; s.fits && k < m->n_signals; k++) {
		unsigned bit;
		if (m->signal[k].fits && overlap_bit(&s, &m->signal[k], m->dlc, &bit)) {
			char msg[400];
			snprintf(msg, sizeof msg,
				 "%s:%d: SG_ %s overlaps SG_ %s (line %d) at bit %u: either may be "
				 "read; a frame hilsim sends cannot hold both",
				 x->name, line, s.name, m->signal[k].name, m->signal[k].line, bit);
			warn(d, msg);
			break;
		}
	}
	hs_dbc_signal *ns = realloc(m->signal, (m->n_signals + 1) * sizeof *ns);
	if (!ns) {
		hs_fail(x->err, HS_ERR_NOMEM, "out of memory");
		return false;
	}
	m->signal = ns;
	m->signal[m->n_signals++] = s;
	return true;
}

static bool parse_message(lexer *x, hs_dbc *d)
{
	int line = x->cur.line;
	hs_dbc_message m = {.line = line};
	uint64_t id, dlc;
	if (!advance(x) || !expect_uint(x, "BO_ id", 4294967295.0, &id) ||
	    !expect_ident(x, "BO_ name", m.name, sizeof m.name) || !expect_punct(x, ':', "BO_") ||
	    !expect_uint(x, "BO_ DLC", 64, &dlc) ||
	    !expect_ident(x, "BO_ sender", m.sender, sizeof m.sender))
		return false;
	if (id == 0xC0000000u) {
		/* VECTOR__INDEPENDENT_SIG_MSG: Vector's store for signals on no
		 * frame (none is sent or received as such): its SG_ lines are
		 * read and dropped */
		while (x->cur.kind != T_END && !(is_keyword(&x->cur) && !tok_is(&x->cur, "SG_")))
			if (!advance(x))
				return false;
		return true;
	}
	m.extended = (id & 0x80000000u) != 0;
	m.id = (uint32_t)(id & 0x1FFFFFFFu);
	m.dlc = (unsigned)dlc;
	if (!m.extended && m.id > 0x7FF) {
		hs_fail(x->err, HS_ERR_PARSE,
			"%s:%d: BO_ %s: id 0x%X does not fit 11 bits (a 29-bit id has bit 31 set)",
			x->name, line, m.name, (unsigned)m.id);
		return false;
	}
	if ((id & 0x60000000u) && m.extended) {
		hs_fail(x->err, HS_ERR_PARSE,
			"%s:%d: BO_ %s: id %llu: not a CAN id (bits 29-30 set)", x->name, line,
			m.name, (unsigned long long)id);
		return false;
	}
	static const unsigned fd_sizes[] = {12, 16, 20, 24, 32, 48, 64};
	bool ok = m.dlc <= 8;
	for (size_t k = 0; k < sizeof fd_sizes / sizeof fd_sizes[0]; k++)
		ok |= m.dlc == fd_sizes[k];
	if (!ok) {
		hs_fail(x->err, HS_ERR_PARSE,
			"%s:%d: BO_ %s: %u bytes: CAN FD frames hold 12, 16, 20, 24, 32, 48 or 64",
			x->name, line, m.name, m.dlc);
		return false;
	}
	for (size_t k = 0; k < d->n_msgs; k++)
		if ((d->msg[k].id == m.id && d->msg[k].extended == m.extended) ||
		    !strcmp(d->msg[k].name, m.name)) {
			hs_fail(x->err, HS_ERR_PARSE,
				"%s:%d: BO_ %s: id or name already used on line %d", x->name, line,
				m.name, d->msg[k].line);
			return false;
		}
	while (tok_is(&x->cur, "SG_"))
		if (!parse_signal(x, d, &m)) {
			free(m.signal);
			return false;
		}
	hs_dbc_message *nm = realloc(d->msg, (d->n_msgs + 1) * sizeof *nm);
	if (!nm) {
		free(m.signal);
		hs_fail(x->err, HS_ERR_NOMEM, "out of memory");
		return false;
	}
	d->msg = nm;
	d->msg[d->n_msgs++] = m;
	return true;
}

/* The frame and signal a CM_/VAL_/BA_ names: BO_ ID [SIG]. FOUND, BAD
 * (a syntax error, err set) or MISSING (no such frame or signal: err says
 * which, and the caller warns and skips the statement, as Vector's tools
 * and cantools do: real files comment on frames they deleted). */
typedef enum { FOUND, BAD, MISSING } target;

static target find_target(lexer *x, hs_dbc *d, const char *what, bool want_signal,
			  hs_dbc_message **m, hs_dbc_signal **s)
{
	int line = x->cur.line;
	uint64_t id;
	if (!expect_uint(x, what, 4294967295.0, &id))
		return BAD;
	*m = msg_by_id(d, id);
	char name[64] = "";
	if (want_signal && !expect_ident(x, what, name, sizeof name))
		return BAD;
	if (!*m) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: %s: no BO_ %llu above%s", x->name, line, what,
			(unsigned long long)id,
			id == 0xC0000000u
			    ? " (VECTOR__INDEPENDENT_SIG_MSG's signals are on no frame)"
			    : "");
		return MISSING;
	}
	if (!want_signal)
		return FOUND;
	*s = sig_by_name(*m, name);
	if (!*s) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: %s: no signal %s in BO_ %s", x->name, line,
			what, name, (*m)->name);
		return MISSING;
	}
	return FOUND;
}

/* A statement that names no frame or signal, or whose text is broken: a
 * warning, and the statement read to its ';'. */
static bool warn_and_skip(lexer *x, hs_dbc *d)
{
	char msg[sizeof x->err->msg + 40];
	snprintf(msg, sizeof msg, "%s; the statement is skipped", x->err->msg);
	warn(d, msg);
	/* to its ';', or to the next statement's keyword where the ';' is
	 * missing (what is left of a broken CM_, VAL_ or BA_ holds none) */
	while (x->cur.kind != T_END && !(x->cur.kind == T_PUNCT && x->cur.punct == ';') &&
	       !is_keyword(&x->cur))
		if (!advance(x))
			return false;
	return x->cur.kind == T_PUNCT ? advance(x) : true;
}

/* The ';' that ends a CM_ or VAL_; where a file left it out (the next
 * statement's keyword, or the end, follows), a warning. */
static bool end_or_warn(lexer *x, hs_dbc *d, const char *what, int line)
{
	if (x->cur.kind == T_END || is_keyword(&x->cur)) {
		char msg[200];
		snprintf(msg, sizeof msg, "%s:%d: %s: no ';' before %.*s (line %d)", x->name, line,
			 what, x->cur.kind == T_END ? 7 : (int)x->cur.len,
			 x->cur.kind == T_END ? "the end" : x->cur.p, x->cur.line);
		warn(d, msg);
		return true;
	}
	return expect_punct(x, ';', what);
}

/* After a BO_ / SG_ / VAL_ keyword: the target read, GO; a missing one
 * warned about and its statement skipped, DONE; a syntax error, FAIL. */
typedef enum { GO, DONE, FAIL } step;

static step target_step(lexer *x, hs_dbc *d, const char *what, bool sig, hs_dbc_message **m,
			hs_dbc_signal **s)
{
	if (!advance(x))
		return FAIL;
	switch (find_target(x, d, what, sig, m, s)) {
	case BAD: /* a broken target (CM_ SG_ 123 "text"): a warning too */
	case MISSING: return warn_and_skip(x, d) ? DONE : FAIL;
	case FOUND: break;
	}
	return GO;
}

static bool parse_comment(lexer *x, hs_dbc *d)
{
	const int line = x->cur.line;
	if (!advance(x))
		return false;
	char **dst = NULL, *scratch = NULL;
	hs_dbc_message *m;
	hs_dbc_signal *s;
	if (tok_is(&x->cur, "BO_") || tok_is(&x->cur, "SG_")) {
		const bool sig = tok_is(&x->cur, "SG_");
		const step st = target_step(x, d, sig ? "CM_ SG_" : "CM_ BO_", sig, &m, &s);
		if (st != GO)
			return st == DONE;
		dst = sig ? &s->comment : &m->comment;
	} else if (tok_is(&x->cur, "BU_") || tok_is(&x->cur, "EV_")) {
		if (!advance(x) || !advance(x)) /* the node's or variable's name */
			return false;
		dst = &scratch; /* a node's comment: read, not kept */
	} else {
		dst = &scratch; /* the network's */
	}
	if (x->cur.kind != T_STR) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: CM_: expected the text as \"...\"", x->name,
			x->cur.line);
		free(scratch);
		return warn_and_skip(x, d);
	}
	free(*dst);
	*dst = dup_tok(&x->cur);
	free(scratch);
	return advance(x) && end_or_warn(x, d, "CM_", line);
}

/* target_step for a statement on a signal (VAL_, SIG_VALTYPE_), with the
 * statement's line. */
static step signal_step(lexer *x, hs_dbc *d, const char *what, int *line, hs_dbc_signal **s)
{
	hs_dbc_message *m;
	*line = x->cur.line;
	return target_step(x, d, what, true, &m, s);
}

static bool parse_values(lexer *x, hs_dbc *d)
{
	int line;
	hs_dbc_signal *s;
	const step st = signal_step(x, d, "VAL_", &line, &s);
	if (st != GO)
		return st == DONE;
	while (x->cur.kind == T_NUM) {
		double v = x->cur.num;
		if (!advance(x))
			return false;
		if (x->cur.kind != T_STR) {
			hs_fail(x->err, HS_ERR_PARSE, "%s:%d: VAL_ %s: expected a description",
				x->name, x->cur.line, s->name);
			return warn_and_skip(x, d);
		}
		hs_dbc_value *nv = realloc(s->values, (s->n_values + 1) * sizeof *nv);
		if (!nv) {
			hs_fail(x->err, HS_ERR_NOMEM, "out of memory");
			return false;
		}
		s->values = nv;
		nv[s->n_values].raw = (int64_t)v;
		nv[s->n_values].text = dup_tok(&x->cur);
		s->n_values++;
		if (!advance(x))
			return false;
	}
	return end_or_warn(x, d, "VAL_", line);
}

/* BA_DEF_, BA_DEF_DEF_: definitions, read to their ';'. */
static bool skip_statement(lexer *x, const char *what)
{
	int line = x->cur.line;
	while (x->cur.kind != T_END && !(x->cur.kind == T_PUNCT && x->cur.punct == ';'))
		if (!advance(x))
			return false;
	if (x->cur.kind == T_END) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: %s: no ';' before the end", x->name, line,
			what);
		return false;
	}
	return advance(x);
}

/* Appends an attribute's value (BA_ or BA_DEF_DEF_) to d. */
static bool keep_attr(lexer *x, hs_dbc *d, const tok *name, hs_dbc_attr_on on, uint32_t id,
		      bool extended, const char *object, const tok *value, int line)
{
	hs_dbc_attr *na = realloc(d->attr, (d->n_attrs + 1) * sizeof *na);
	if (!na) {
		hs_fail(x->err, HS_ERR_NOMEM, "out of memory");
		return false;
	}
	d->attr = na;
	hs_dbc_attr *t = &na[d->n_attrs];
	memset(t, 0, sizeof *t);
	snprintf(t->name, sizeof t->name, "%.*s", (int)name->len, name->p);
	t->on = on;
	t->id = id;
	t->extended = extended;
	snprintf(t->object, sizeof t->object, "%s", object);
	t->is_string = value->kind == T_STR;
	t->number = value->kind == T_NUM ? value->num : 0.0;
	if (!(t->text = dup_tok(value))) {
		hs_fail(x->err, HS_ERR_NOMEM, "out of memory");
		return false;
	}
	t->line = line;
	d->n_attrs++;
	return true;
}

/* BA_ "Name" [BU_ node | BO_ id | SG_ id signal | EV_ var] value ; every
 * one kept (hs_dbc_attribute); GenMsgCycleTime also gives the frame's
 * period. */
static bool parse_attribute(lexer *x, hs_dbc *d)
{
	int line = x->cur.line;
	if (!advance(x))
		return false;
	if (x->cur.kind != T_STR) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: BA_: expected the attribute's name", x->name,
			line);
		return false;
	}
	tok name = x->cur;
	char what[96];
	snprintf(what, sizeof what, "BA_ \"%.*s\"", (int)(name.len < 64 ? name.len : 64), name.p);
	if (!advance(x))
		return false;
	hs_dbc_attr_on on = HS_DBC_ON_NETWORK;
	hs_dbc_message *m = NULL;
	hs_dbc_signal *s = NULL;
	char object[64] = "";
	if (tok_is(&x->cur, "BO_") || tok_is(&x->cur, "SG_")) {
		const bool sig = tok_is(&x->cur, "SG_");
		on = sig ? HS_DBC_ON_SIGNAL : HS_DBC_ON_FRAME;
		const step st = target_step(x, d, what, sig, &m, &s);
		if (st != GO)
			return st == DONE;
		if (sig)
			snprintf(object, sizeof object, "%s", s->name);
	} else if (tok_is(&x->cur, "BU_") || tok_is(&x->cur, "EV_")) {
		on = tok_is(&x->cur, "BU_") ? HS_DBC_ON_NODE : HS_DBC_ON_ENVVAR;
		if (!advance(x) || !expect_ident(x, what, object, sizeof object))
			return false;
	}
	if (x->cur.kind != T_NUM && x->cur.kind != T_STR) {
		hs_fail(x->err, HS_ERR_PARSE,
			"%s:%d: %s: expected a number or a string as the value", x->name,
			x->cur.line, what);
		return warn_and_skip(x, d);
	}
	tok value = x->cur;
	if (name.len == 15 && !memcmp(name.p, "GenMsgCycleTime", 15)) {
		if (on != HS_DBC_ON_FRAME || value.kind != T_NUM || value.num < 0 ||
		    value.num > 1e6) {
			hs_fail(x->err, HS_ERR_PARSE,
				"%s:%d: %s: needs BO_ ID and a period of 0..1e6 ms", x->name, line,
				what);
			return false;
		}
		m->cycle_ms = value.num;
	}
	if (!keep_attr(x, d, &name, on, m ? m->id : 0, m && m->extended, object, &value, line))
		return false;
	return advance(x) && expect_punct(x, ';', "BA_");
}

/* SIG_VALTYPE_ ID SIG : 1|2 ; the signal holds an IEEE 754 float32 (1)
 * or float64 (2), whose length must be 32 or 64. */
static bool parse_valtype(lexer *x, hs_dbc *d)
{
	int line;
	hs_dbc_signal *s;
	const step st = signal_step(x, d, "SIG_VALTYPE_", &line, &s);
	if (st != GO)
		return st == DONE;
	uint64_t kind;
	if (!expect_punct(x, ':', "SIG_VALTYPE_") || !expect_uint(x, "SIG_VALTYPE_", 3, &kind))
		return false;
	const unsigned bits = kind == 1 ? 32 : kind == 2 ? 64 : 0;
	if (kind != 0 && s->length != bits) {
		hs_fail(x->err, HS_ERR_PARSE,
			"%s:%d: SIG_VALTYPE_ %s: %s needs %u bits, the signal has %u", x->name,
			line, s->name,
			bits == 32   ? "float32 (1)"
			: bits == 64 ? "float64 (2)"
				     : "type 3",
			bits ? bits : 0, s->length);
		return false;
	}
	s->float_bits = bits;
	return expect_punct(x, ';', "SIG_VALTYPE_");
}

/* BA_DEF_DEF_ "Name" value ; the default, kept beside the values. */
static bool parse_attribute_default(lexer *x, hs_dbc *d)
{
	int line = x->cur.line;
	if (!advance(x))
		return false;
	if (x->cur.kind != T_STR) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: BA_DEF_DEF_: expected the attribute's name",
			x->name, line);
		return false;
	}
	tok name = x->cur;
	if (!advance(x))
		return false;
	if (x->cur.kind != T_NUM && x->cur.kind != T_STR) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: BA_DEF_DEF_: expected a number or a string",
			x->name, line);
		return warn_and_skip(x, d);
	}
	tok value = x->cur;
	if (!keep_attr(x, d, &name, HS_DBC_DEFAULT, 0, false, "", &value, line))
		return false;
	return advance(x) && expect_punct(x, ';', "BA_DEF_DEF_");
}

/* One statement from the keyword at x->cur; false with err set. */
static bool statement(lexer *x, hs_dbc *d)
{
	tok *t = &x->cur;
	if (tok_is(t, "VERSION")) {
		if (!advance(x))
			return false;
		if (x->cur.kind == T_STR && !advance(x))
			return false;
	} else if (tok_is(t, "NS_")) { /* the keyword list, up to BS_ */
		if (!advance(x) || !expect_punct(x, ':', "NS_"))
			return false;
		while (x->cur.kind == T_IDENT && !tok_is(&x->cur, "BS_"))
			if (!advance(x))
				return false;
	} else if (tok_is(t, "BS_")) { /* to the end of its line */
		int line = t->line;
		if (!advance(x))
			return false;
		while (x->cur.kind != T_END && x->cur.line == line)
			if (!advance(x))
				return false;
	} else if (tok_is(t, "BU_")) { /* the node names, over lines, to a keyword */
		if (!advance(x) || !expect_punct(x, ':', "BU_"))
			return false;
		/* (a name ending in '_' is taken for a statement's keyword that
		 * hilsim does not know, and refused as such) */
		while (x->cur.kind == T_IDENT && !is_keyword(&x->cur) &&
		       x->cur.p[x->cur.len - 1] != '_')
			if (!advance(x))
				return false;
	} else if (tok_is(t, "VAL_TABLE_") || tok_is(t, "BO_TX_BU_") || tok_is(t, "SG_MUL_VAL_")) {
		/* named value tables, a frame's other senders and extended
		 * multiplexing's value ranges: they change no signal's
		 * layout; read to their ';' */
		return skip_statement(x, tok_is(t, "BO_TX_BU_")     ? "BO_TX_BU_"
					 : tok_is(t, "SG_MUL_VAL_") ? "SG_MUL_VAL_"
								    : "VAL_TABLE_");
	} else if (tok_is(t, "SIG_VALTYPE_")) {
		return parse_valtype(x, d);
	} else if (tok_is(t, "BO_")) {
		return parse_message(x, d);
	} else if (tok_is(t, "CM_")) {
		return parse_comment(x, d);
	} else if (tok_is(t, "VAL_")) {
		return parse_values(x, d);
	} else if (tok_is(t, "BA_DEF_")) { /* a type: read to its ';' */
		return skip_statement(x, "BA_DEF_");
	} else if (tok_is(t, "BA_DEF_DEF_")) {
		return parse_attribute_default(x, d);
	} else if (tok_is(t, "BA_")) {
		return parse_attribute(x, d);
	} else if (tok_is(t, "SG_")) {
		hs_fail(x->err, HS_ERR_PARSE, "%s:%d: SG_ outside a BO_", x->name, t->line);
		return false;
	} else {
		hs_fail(x->err, HS_ERR_PARSE,
			"%s:%d: %.*s: not supported (hilsim reads VERSION, NS_, BS_, BU_, "
			"BO_, SG_, SG_MUL_VAL_, SIG_VALTYPE_, CM_, VAL_, VAL_TABLE_, "
			"BO_TX_BU_, BA_DEF_, BA_DEF_DEF_ and BA_)",
			x->name, t->line, (int)(t->len < 40 ? t->len : 40), t->p);
		return false;
	}
	return true;
}

/* Every statement of the file. A statement in error is recorded and the
 * reader goes on at the next statement's keyword, so that all of a file's
 * errors are reported (in err: the first, then "and N more:" with each
 * one's line and text while room lasts); a token the lexer cannot read (a
 * string that never ends, a number out of range) ends the file there. */
static bool parse_all(lexer *x, hs_dbc *d)
{
	if (!advance(x))
		return false;
	char first[sizeof x->err->msg] = "", more[sizeof x->err->msg] = "";
	size_t n_err = 0, more_len = 0;
	bool lexer_ok = true;
	while (lexer_ok && x->cur.kind != T_END) {
		const char *start = x->cur.p;
		if (statement(x, d))
			continue;
		if (n_err++ == 0)
			snprintf(first, sizeof first, "%s", x->err->msg);
		else if (more_len < sizeof more - 1)
			more_len += (size_t)snprintf(more + more_len, sizeof more - more_len,
						     "%s%s", more_len ? "; " : "", x->err->msg);
		/* on to the next statement's keyword (past this one's, where
		 * it failed there; SG_ belongs to its BO_); a token the lexer
		 * cannot read (its error already recorded) ends the file */
		if (x->cur.p == start)
			lexer_ok = advance(x);
		while (lexer_ok && x->cur.kind != T_END &&
		       !(is_keyword(&x->cur) && !tok_is(&x->cur, "SG_")))
			lexer_ok = advance(x);
	}
	if (n_err == 0)
		return true;
	if (n_err == 1)
		hs_fail(x->err, HS_ERR_PARSE, "%s", first);
	else
		hs_fail(x->err, HS_ERR_PARSE, "%s; and %zu more: %s", first, n_err - 1, more);
	return false;
}

hs_status hs_dbc_load_string(const char *text, const char *name, hs_dbc *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	snprintf(out->path, sizeof out->path, "%s", name);
	hs_err local;
	lexer x = {.name = name, .s = text, .line = 1, .err = err ? err : &local};
	if (!parse_all(&x, out)) {
		hs_dbc_free(out);
		return HS_ERR_PARSE;
	}
	return HS_OK;
}

hs_status hs_dbc_load_file(const char *path, hs_dbc *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	FILE *f = fopen(path, "rb");
	if (!f)
		return hs_fail(err, HS_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
	size_t cap = 1 << 16, n = 0;
	char *buf = malloc(cap);
	for (size_t got; buf && (got = fread(buf + n, 1, cap - n - 1, f)) > 0;) {
		n += got;
		if (n + 1 == cap) {
			if (cap >= (size_t)64 << 20) {
				free(buf);
				fclose(f);
				return hs_fail(err, HS_ERR_INVALID, "%s: larger than 64 MiB", path);
			}
			char *nb = realloc(buf, cap *= 2);
			if (!nb)
				free(buf);
			buf = nb;
		}
	}
	fclose(f);
	if (!buf)
		return hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
	buf[n] = '\0';
	if (strlen(buf) != n) {
		free(buf);
		return hs_fail(err, HS_ERR_PARSE, "%s: holds a NUL byte: not a DBC text", path);
	}
	hs_status st = hs_dbc_load_string(buf, path, out, err);
	free(buf);
	return st;
}

void hs_dbc_free(hs_dbc *d)
{
	for (size_t k = 0; k < d->n_msgs; k++) {
		hs_dbc_message *m = &d->msg[k];
		for (size_t j = 0; j < m->n_signals; j++) {
			for (size_t v = 0; v < m->signal[j].n_values; v++)
				free(m->signal[j].values[v].text);
			free(m->signal[j].values);
			free(m->signal[j].comment);
		}
		free(m->signal);
		free(m->comment);
	}
	for (size_t k = 0; k < d->n_attrs; k++)
		free(d->attr[k].text);
	free(d->attr);
	d->attr = NULL;
	d->n_attrs = 0;
	free(d->msg);
	free(d->warnings);
	d->msg = NULL;
	d->n_msgs = 0;
	d->warnings = NULL;
	d->n_warnings = 0;
}

const hs_dbc_message *hs_dbc_message_by_name(const hs_dbc *d, const char *name)
{
	for (size_t k = 0; k < d->n_msgs; k++)
		if (!strcmp(d->msg[k].name, name))
			return &d->msg[k];
	return NULL;
}

const hs_dbc_message *hs_dbc_message_by_id(const hs_dbc *d, uint32_t id, bool extended)
{
	for (size_t k = 0; k < d->n_msgs; k++)
		if (d->msg[k].id == id && d->msg[k].extended == extended)
			return &d->msg[k];
	return NULL;
}

const hs_dbc_attr *hs_dbc_attribute(const hs_dbc *d, const char *name, const hs_dbc_message *m,
				    const hs_dbc_signal *s)
{
	const hs_dbc_attr *def = NULL;
	for (size_t k = 0; k < d->n_attrs; k++) {
		const hs_dbc_attr *a = &d->attr[k];
		if (strcmp(a->name, name))
			continue;
		if (a->on == HS_DBC_DEFAULT)
			def = a;
		else if (s ? a->on == HS_DBC_ON_SIGNAL && m && a->id == m->id &&
				 a->extended == m->extended && !strcmp(a->object, s->name)
			 : m ? a->on == HS_DBC_ON_FRAME && a->id == m->id &&
				   a->extended == m->extended
			     : a->on == HS_DBC_ON_NETWORK)
			return a;
	}
	return def;
}

const hs_dbc_signal *hs_dbc_signal_by_name(const hs_dbc_message *m, const char *name)
{
	for (size_t k = 0; k < m->n_signals; k++)
		if (!strcmp(m->signal[k].name, name))
			return &m->signal[k];
	return NULL;
}

/* ---- packing ---- */

/* Walks the signal's bits LSB first: Intel up from the start bit;
 * Motorola from the LSB, which lies length-1 steps down the sawtooth from
 * the start (MSB). */
uint64_t hs_dbc_get_raw(const uint8_t *data, const hs_dbc_signal *s)
{
	unsigned pos[64];
	signal_bits(s, HS_CAN_MAX_DATA, pos);
	uint64_t v = 0;
	for (unsigned i = 0; i < s->length; i++)
		if (pos[i] <
		    8 * HS_CAN_MAX_DATA) /* a signal that does not fit: its bits in range */
			v |= (uint64_t)((data[pos[i] / 8] >> (pos[i] % 8)) & 1u) << i;
	return v;
}

void hs_dbc_set_raw(uint8_t *data, const hs_dbc_signal *s, uint64_t raw)
{
	unsigned pos[64];
	signal_bits(s, HS_CAN_MAX_DATA, pos);
	for (unsigned i = 0; i < s->length; i++) {
		if (pos[i] >= 8 * HS_CAN_MAX_DATA)
			continue; /* a signal that does not fit: its bits in range */
		uint8_t bit = (uint8_t)(1u << (pos[i] % 8));
		if ((raw >> i) & 1u)
			data[pos[i] / 8] |= bit;
		else
			data[pos[i] / 8] &= (uint8_t)~bit;
	}
}

int64_t hs_dbc_raw_to_int(const hs_dbc_signal *s, uint64_t raw)
{
	if (!s->is_signed || s->length == 64)
		return (int64_t)raw;
	uint64_t sign = 1ull << (s->length - 1);
	return (int64_t)((raw ^ sign) - sign);
}

/* A float signal's raw bits as the IEEE 754 value they hold. */
static double float_of_raw(const hs_dbc_signal *s, uint64_t raw)
{
	if (s->float_bits == 32) {
		uint32_t b = (uint32_t)raw;
		float f;
		memcpy(&f, &b, sizeof f);
		return f;
	}
	double d;
	memcpy(&d, &raw, sizeof d);
	return d;
}

double hs_dbc_decode(const uint8_t *data, const hs_dbc_signal *s)
{
	uint64_t raw = hs_dbc_get_raw(data, s);
	double r = s->float_bits  ? float_of_raw(s, raw)
		   : s->is_signed ? (double)hs_dbc_raw_to_int(s, raw)
				  : (double)raw;
	return r * s->factor + s->offset;
}

/* A float signal: the value (v - offset) / factor as IEEE 754 bits, within
 * the range where one is given; false where clamped or NaN. */
/* v within the signal's physical range where it has one, NaN as 0; false
 * where either was needed. */
static bool clamp_physical(const hs_dbc_signal *s, double *v)
{
	bool ok = !isnan(*v);
	if (!ok)
		*v = 0.0;
	if (s->min < s->max) {
		if (*v < s->min || *v > s->max)
			ok = false;
		*v = *v < s->min ? s->min : *v > s->max ? s->max : *v;
	}
	return ok;
}

static bool encode_float(uint8_t *data, const hs_dbc_signal *s, double v)
{
	const bool ok = clamp_physical(s, &v);
	const double r = (v - s->offset) / s->factor;
	uint64_t raw;
	if (s->float_bits == 32) {
		float f = (float)r;
		uint32_t b;
		memcpy(&b, &f, sizeof b);
		raw = b;
	} else {
		memcpy(&raw, &r, sizeof raw);
	}
	hs_dbc_set_raw(data, s, raw);
	return ok;
}

bool hs_dbc_encode(uint8_t *data, const hs_dbc_signal *s, double v)
{
	if (s->float_bits)
		return encode_float(data, s, v);
	bool ok = clamp_physical(s, &v);
	double r = nearbyint((v - s->offset) / s->factor);
	/* the bounds in integers, compared against 2^n (exact in a double):
	 * 2^n - 1 is not a double past 53 bits, and rounded up it wrapped
	 * under the mask (1e30 into 60 bits gave raw 0) */
	double top = ldexp(1.0, (int)s->length - (s->is_signed ? 1 : 0));
	uint64_t raw;
	if (s->is_signed) {
		int64_t max =
		    s->length == 64 ? INT64_MAX : (int64_t)((1ull << (s->length - 1)) - 1);
		int64_t i = r >= top ? max : r < -top ? -max - 1 : (int64_t)r;
		ok &= r < top && r >= -top;
		raw = (uint64_t)i;
	} else {
		uint64_t max = s->length == 64 ? UINT64_MAX : (1ull << s->length) - 1;
		raw = r >= top ? max : r < 0 ? 0 : (uint64_t)r;
		ok &= r < top && r >= 0;
	}
	if (s->length < 64)
		raw &= (1ull << s->length) - 1;
	hs_dbc_set_raw(data, s, raw);
	return ok;
}

void hs_dbc_encode_wrapped(uint8_t *data, const hs_dbc_signal *s, int64_t raw)
{
	uint64_t r = (uint64_t)raw;
	if (s->length < 64)
		r &= (1ull << s->length) - 1;
	hs_dbc_set_raw(data, s, r);
}
