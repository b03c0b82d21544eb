/* Motor config files: the key table, presets, and the writer. */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "hilsim/config.h"
#include "hs_format.h"
#include "hs_ini.h"
#include "hs_motor_keys.h"

typedef struct load_ctx {
	hs_motor_params *p;
	int seen_line[48];  /* >= hs_motor_n_keys */
	int header_line[4]; /* per section: motor, encoder, thermal, driver; 0 = not seen */
} load_ctx;

static int section_index(const char *s)
{
	return strcmp(s, "motor") == 0     ? 0
	       : strcmp(s, "encoder") == 0 ? 1
	       : strcmp(s, "thermal") == 0 ? 2
	       : strcmp(s, "driver") == 0  ? 3
					   : -1;
}

static hs_status on_key(void *user, const char *section, const char *key, const char *value,
			int *line, int section_line, hs_err *err)
{
	load_ctx *c = user;
	int si = section_index(section);
	if (si < 0) {
		*line = section_line ? section_line : *line;
		return hs_fail(err, HS_ERR_PARSE,
			       "[%s]: unknown section (expected [motor], [encoder], [thermal] or "
			       "[driver])",
			       section);
	}
	if (!key) { /* the header itself: once a section, as every key is once */
		if (c->header_line[si])
			return hs_fail(err, HS_ERR_PARSE,
				       "[%s]: section given twice (first on line %d)", section,
				       c->header_line[si]);
		c->header_line[si] = *line;
		return HS_OK;
	}
	if (!c->header_line[si])
		c->header_line[si] = section_line ? section_line : *line;

	size_t n = 0;
	while (n < hs_motor_n_keys && !(strcmp(hs_motor_keys[n].section, section) == 0 &&
					strcmp(hs_motor_keys[n].key, key) == 0))
		n++;
	if (n == hs_motor_n_keys)
		return hs_fail(err, HS_ERR_PARSE, "[%s] %s = %s: unknown key", section, key, value);
	const hs_motor_key *k = &hs_motor_keys[n];
	if (c->seen_line[n])
		return hs_fail(err, HS_ERR_PARSE, "%s = %s: key given twice (first on line %d)",
			       key, value, c->seen_line[n]);
	c->seen_line[n] = *line;

	char *field = (char *)c->p + k->offset;
	hs_err e2;
	unsigned long u;
	double v;
	switch (k->kind) {
	case HS_KEY_DOUBLE:
		if (hs_parse_double(value, &v))
			return hs_fail(err, HS_ERR_PARSE, "%s = '%s': not a finite number", key,
				       value);
		if (!hs_motor_key_sign_ok(k, v))
			return hs_fail(err, HS_ERR_INVALID, "%s = %s: must be %s", key, value,
				       k->rule);
		if (hs_motor_param_check(key, v, &e2))
			return hs_fail(err, HS_ERR_INVALID, "%s", e2.msg);
		*(double *)field = v;
		break;
	case HS_KEY_CPR:
		if (hs_parse_uint(value, UINT32_MAX, &u) || u == 0 || u % 4 != 0)
			return hs_fail(err, HS_ERR_INVALID, "%s = '%s': must be %s", key, value,
				       k->rule);
		*(uint32_t *)field = (uint32_t)u;
		break;
	case HS_KEY_BITS:
		if (hs_parse_uint(value, 64, &u) || (u != 16 && u != 32 && u != 64))
			return hs_fail(err, HS_ERR_INVALID, "%s = '%s': must be %s", key, value,
				       k->rule);
		*(unsigned *)field = (unsigned)u;
		break;
	case HS_KEY_MODE:
		if (hs_duty_mode_from_name(value, (hs_duty_mode *)field))
			return hs_fail(err, HS_ERR_INVALID, "%s = '%s': must be %s", key, value,
				       k->rule);
		break;
	case HS_KEY_CHOICE: {
		int ch = hs_motor_key_choice(k, value);
		if (ch < 0)
			return hs_fail(err, HS_ERR_INVALID, "%s = '%s': must be %s", key, value,
				       k->rule);
		*(int *)(void *)field = ch;
		break;
	}
	}
	return HS_OK;
}

hs_status hs_motor_set_key(hs_motor_params *p, const char *key, const char *value, hs_err *err)
{
	/* the loader's own rules, as if "[section] key = value" were in a file */
	size_t n = 0;
	while (n < hs_motor_n_keys && strcmp(hs_motor_keys[n].key, key) != 0)
		n++;
	if (n == hs_motor_n_keys)
		return hs_fail(err, HS_ERR_PARSE, "motor.%s: not a motor config key", key);
	/* "*F": the motor's own value times F (a campaign's draws around the
	 * nominal value) */
	char scaled[64];
	if (value[0] == '*') {
		double f, *v = (double *)(void *)((char *)p + hs_motor_keys[n].offset);
		if (hs_motor_keys[n].kind != HS_KEY_DOUBLE || hs_parse_double(value + 1, &f) ||
		    !isfinite(f))
			return hs_fail(err, HS_ERR_INVALID,
				       "motor.%s = %s: *F scales a number key by a finite F", key,
				       value);
		snprintf(scaled, sizeof scaled, "%.17g", *v * f);
		value = scaled;
	}
	load_ctx c = {.p = p};
	int line = 0;
	hs_err e;
	hs_status st = on_key(&c, hs_motor_keys[n].section, key, value, &line, 0, &e);
	if (st)
		return hs_fail(err, st, "motor.%s: %s", key, e.msg);
	if ((st = hs_motor_params_validate(p, &e)))
		return hs_fail(err, st, "motor.%s = %s: %s", key, value, e.msg);
	return HS_OK;
}

hs_status hs_motor_load_string(const char *text, const char *name, hs_motor_params *out,
			       hs_err *err)
{
	hs_motor_params p;
	hs_motor_params_defaults(&p);
	load_ctx c = {.p = &p};
	hs_status st = hs_ini_parse_string(text, name, on_key, &c, err);
	if (st)
		return st;
	for (size_t n = 0; n < hs_motor_n_keys; n++) {
		if (!hs_motor_keys[n].required || c.seen_line[n])
			continue;
		int si = section_index(hs_motor_keys[n].section);
		if (!c.header_line[si])
			return hs_fail(err, HS_ERR_PARSE, "%s: missing section [%s] (needs key %s)",
				       name, hs_motor_keys[n].section, hs_motor_keys[n].key);
		return hs_fail(err, HS_ERR_PARSE, "%s:%d: [%s]: missing key %s (must be %s)", name,
			       c.header_line[si], hs_motor_keys[n].section, hs_motor_keys[n].key,
			       hs_motor_keys[n].rule);
	}
	hs_err e;
	if ((st = hs_motor_params_validate(&p, &e))) {
		/* a message about one key ("KEY = V: ...") names its line */
		for (size_t n = 0; n < hs_motor_n_keys; n++) {
			size_t kl = strlen(hs_motor_keys[n].key);
			if (c.seen_line[n] && !strncmp(e.msg, hs_motor_keys[n].key, kl) &&
			    !strncmp(e.msg + kl, " = ", 3))
				return hs_fail(err, st, "%s:%d: %s", name, c.seen_line[n], e.msg);
		}
		return hs_fail(err, st, "%s: %s", name, e.msg);
	}
	*out = p;
	return HS_OK;
}

hs_status hs_motor_load_file(const char *path, hs_motor_params *out, hs_err *err)
{
	char *text;
	hs_status st = hs_read_file(path, &text, err);
	if (st)
		return st;
	st = hs_motor_load_string(text, path, out, err);
	free(text);
	return st;
}

/* The preset texts are generated at build time from presets/<name>.ini. */
extern const char *const hs_preset_names[];
extern const char *const hs_preset_texts[];
extern const size_t hs_preset_n;

size_t hs_preset_count(void)
{
	return hs_preset_n;
}

const char *hs_preset_name(size_t i)
{
	return i < hs_preset_n ? hs_preset_names[i] : NULL;
}

const char *hs_preset_text(const char *name)
{
	for (size_t i = 0; i < hs_preset_n; i++)
		if (strcmp(name, hs_preset_names[i]) == 0)
			return hs_preset_texts[i];
	return NULL;
}

hs_status hs_motor_load(const char *file_or_preset, hs_motor_params *out, hs_err *err)
{
	struct stat sb;
	const char *text = hs_preset_text(file_or_preset);
	if (text && stat(file_or_preset, &sb) != 0) {
		char name[128];
		snprintf(name, sizeof name, "preset %s", file_or_preset);
		return hs_motor_load_string(text, name, out, err);
	}
	if (stat(file_or_preset, &sb) != 0 && !strchr(file_or_preset, '/') &&
	    !strstr(file_or_preset, ".ini")) {
		char list[256] = "";
		for (size_t i = 0; i < hs_preset_n; i++)
			snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s",
				 i ? ", " : "", hs_preset_names[i]);
		return hs_fail(err, HS_ERR_INVALID,
			       "'%s' is neither a motor config file nor a preset (presets: %s)",
			       file_or_preset, list);
	}
	return hs_motor_load_file(file_or_preset, out, err);
}

hs_status hs_motor_write(FILE *f, const hs_motor_params *p, const char *comment)
{
	char b[11][40];
	const double v[] = {p->R_ohm,     p->L_H,     p->Kt_Nm_per_A,    p->Ke_V_s_per_rad,
			    p->Vbat_V,    p->J_kg_m2, p->b_Nm_s_per_rad, p->tau_coulomb_Nm,
			    p->gear_ratio};
	for (size_t k = 0; k < sizeof v / sizeof v[0]; k++)
		hs_format_double(b[k], sizeof b[k], v[k]);
	if (comment) { /* "; " lines, wrapped at a space within 96 characters (the
			* loader takes lines of at most 199) */
		for (const char *s = comment; *s;) {
			int len = (int)strcspn(s, "\n");
			int cut = len;
			while (cut > 96) {
				int sp = cut;
				while (sp > 0 && (sp > 96 || s[sp] != ' '))
					sp--;
				cut = sp > 0 ? sp : 96; /* no space: cut the word */
			}
			fprintf(f, "; %.*s\n", cut, s);
			s += cut;
			s += *s == ' ' || *s == '\n';
		}
	}
	fprintf(f,
		"[motor]\nR_ohm = %s\nL_H = %s\nKt_Nm_per_A = %s\nKe_V_s_per_rad = %s\nVbat_V = "
		"%s\nJ_kg_m2 = %s\nb_Nm_s_per_rad = %s\ntau_coulomb_Nm = %s\n",
		b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]);
	if (p->tau_static_Nm > 0.0) /* optional: written only when set */
		fprintf(f, "tau_static_Nm = %s\n",
			hs_format_double(b[9], sizeof b[9], p->tau_static_Nm));
	if (p->stribeck_speed_rad_s > 0.0)
		fprintf(f, "stribeck_speed_rad_s = %s\n",
			hs_format_double(b[9], sizeof b[9], p->stribeck_speed_rad_s));
	fprintf(f, "gear_ratio = %s\nduty_mode = %s\n\n[encoder]\ncpr = %u\ncounter_bits = %u\n",
		b[8], hs_duty_mode_name(p->duty_mode), (unsigned)p->cpr, p->counter_bits);
	if (hs_motor_has_thermal(p)) { /* optional: written only when on */
		fprintf(f, "\n[thermal]\n");
		for (size_t k = 0; k < hs_motor_n_keys; k++)
			if (strcmp(hs_motor_keys[k].section, "thermal") == 0)
				fprintf(
				    f, "%s = %s\n", hs_motor_keys[k].key,
				    hs_format_double(b[10], sizeof b[10], hs_motor_key_get(p, k)));
	}
	if (hs_motor_has_driver(p)) { /* optional: written only when on */
		fprintf(f, "\n[driver]\n");
		for (size_t k = 0; k < hs_motor_n_keys; k++) {
			const hs_motor_key *d = &hs_motor_keys[k];
			if (strcmp(d->section, "driver") != 0)
				continue;
			double x = hs_motor_key_get(p, k);
			if (d->kind == HS_KEY_CHOICE)
				fprintf(f, "%s = %s\n", d->key, d->names[(int)x]);
			else
				fprintf(f, "%s = %s\n", d->key,
					hs_format_double(b[10], sizeof b[10], x));
		}
	}
	return ferror(f) ? HS_ERR_IO : HS_OK;
}
