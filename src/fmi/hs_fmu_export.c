/* hilsim's motor as an FMU: the modelDescription from the variable table,
 * the start values, the zip (libzip). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zip.h>

#include "../config/hs_motor_keys.h"
#include "../util/hs_format.h"
#include "fmu/hs_fmu_model.h"
#include "hilsim/crc32.h"
#include "hilsim/fmu.h"
#include "hs_fmu_vars.h"

/* Each unit the variables use, in SI base units (FMI's <BaseUnit>). */
static const struct unit_def {
	const char *name;
	int kg, m, s, A, K, rad;
	double offset; /* degC = K - 273.15 */
} units[] = {
    {"s", 0, 0, 1, 0, 0, 0, 0},          {"Ohm", 1, 2, -3, -2, 0, 0, 0},
    {"H", 1, 2, -2, -2, 0, 0, 0},        {"N.m/A", 1, 2, -2, -1, 0, 0, 0},
    {"V.s/rad", 1, 2, -2, -1, 0, -1, 0}, {"V", 1, 2, -3, -1, 0, 0, 0},
    {"kg.m2", 1, 2, 0, 0, 0, 0, 0},      {"N.m.s/rad", 1, 2, -1, 0, 0, -1, 0},
    {"N.m", 1, 2, -2, 0, 0, 0, 0},       {"rad/s", 0, 0, -1, 0, 0, 1, 0},
    {"rad", 0, 0, 0, 0, 0, 1, 0},        {"A", 0, 0, 0, 1, 0, 0, 0},
    {"K/W", -1, -2, 3, 0, 1, 0, 0},      {"degC", 0, 0, 0, 0, 1, 0, 273.15},
    {"1/K", 0, 0, 0, 0, -1, 0, 0},       {"Hz", 0, 0, -1, 0, 0, 0, 0},
};

static const char *type3(hs_fv_type t)
{
	return t == HS_FV_FLOAT64 ? "Float64"
	       : t == HS_FV_INT32 ? "Int32"
	       : t == HS_FV_INT64 ? "Int64"
				  : "Boolean";
}

static const char *type2(hs_fv_type t)
{
	return t == HS_FV_FLOAT64 ? "Real" : t == HS_FV_BOOLEAN ? "Boolean" : "Integer";
}

static const char *causality(hs_fv_causality c, int version)
{
	switch (c) {
	case HS_FV_INDEPENDENT: return "independent";
	case HS_FV_STRUCTURAL: return version == 3 ? "structuralParameter" : "parameter";
	case HS_FV_PARAMETER: return "parameter";
	case HS_FV_INPUT: return "input";
	case HS_FV_OUTPUT: return "output";
	}
	return "local";
}

static const char *variability(const hs_fmu_var *v)
{
	if (v->causality == HS_FV_STRUCTURAL || v->causality == HS_FV_PARAMETER)
		return "fixed";
	return v->type == HS_FV_FLOAT64 ? "continuous" : "discrete";
}

/* The start value of v as the FMU starts (inputs and parameters). */
static bool start_of(const hs_fmu_export_opts *o, const hs_fmu_var *v, char *buf, size_t cap)
{
	switch (v->what) {
	case HS_FV_SOLVER: snprintf(buf, cap, "%d", (int)o->solver); return true;
	case HS_FV_KEY:
		if (v->type == HS_FV_FLOAT64)
			snprintf(buf, cap, "%.17g", hs_motor_key_get(o->motor, v->key));
		else
			snprintf(buf, cap, "%.0f", hs_motor_key_get(o->motor, v->key));
		return true;
	case HS_FV_DUTY:
	case HS_FV_LOAD: snprintf(buf, cap, "0"); return true;
	case HS_FV_F_RSCALE:
	case HS_FV_F_FSCALE: snprintf(buf, cap, "1"); return true;
	case HS_FV_F_LOCKED:
	case HS_FV_F_ENC_STUCK:
	case HS_FV_F_OPEN: snprintf(buf, cap, "false"); return true;
	default: return false;
	}
}

/* The inputs a feedthrough output of axis a depends on, as value
 * references (FMI 3) or 1-based indices (FMI 2: the index is vr + 1). */
static void dependencies(FILE *f, const hs_fmu_var *v, int version)
{
	uint32_t deps[4];
	size_t n = 0;
	if (v->feedthrough) {
		deps[n++] = 2 + (uint32_t)hs_motor_key_find("Vbat_V");
		deps[n++] = hs_fmu_var_vr(HS_FV_DUTY, v->axis);
		if (v->what != HS_FV_VOLTAGE) {
			deps[n++] = hs_fmu_var_vr(HS_FV_F_RSCALE, v->axis);
			deps[n++] = hs_fmu_var_vr(HS_FV_F_OPEN, v->axis);
		}
	}
	/* ascending, as FMI 2 requires */
	for (size_t i = 1; i < n; i++)
		for (size_t j = i; j > 0 && deps[j - 1] > deps[j]; j--) {
			uint32_t t = deps[j];
			deps[j] = deps[j - 1];
			deps[j - 1] = t;
		}
	fputs(" dependencies=\"", f);
	for (size_t i = 0; i < n; i++)
		fprintf(f, "%s%u", i ? " " : "", deps[i] + (version == 2 ? 1u : 0u));
	fputc('"', f);
}

static void write_units(FILE *f)
{
	fputs("  <UnitDefinitions>\n", f);
	for (size_t k = 0; k < sizeof units / sizeof units[0]; k++) {
		const struct unit_def *u = &units[k];
		fprintf(f, "    <Unit name=\"%s\"><BaseUnit", u->name);
		const char *names[] = {"kg", "m", "s", "A", "K", "rad"};
		int e[] = {u->kg, u->m, u->s, u->A, u->K, u->rad};
		for (int i = 0; i < 6; i++)
			if (e[i])
				fprintf(f, " %s=\"%d\"", names[i], e[i]);
		if (u->offset != 0.0)
			fprintf(f, " offset=\"%.17g\"", u->offset);
		fputs("/></Unit>\n", f);
	}
	fputs("  </UnitDefinitions>\n", f);
}

hs_status hs_fmu_write_model_description(FILE *f, const hs_fmu_export_opts *o, const char *token,
					 hs_err *err)
{
	int ver = o->fmi_version;
	if (ver != 2 && ver != 3)
		return hs_fail(err, HS_ERR_INVALID, "--fmi %d: must be 2 or 3", ver);
	size_t nv = hs_fmu_var_count(o->n_axes);
	fprintf(f,
		"<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"%s\""
		" modelName=\"" HS_FMU_MODEL_ID "\"",
		ver == 3 ? "3.0" : "2.0");
	fprintf(f, " %s=\"%s\"", ver == 3 ? "instantiationToken" : "guid", token);
	fputs(" description=\"hilsim DC motor bank (", f);
	hs_xml_text(f, o->motor_name ? o->motor_name : "motor");
	fprintf(f,
		", %u axes, %s, dt %.17g s)\" generationTool=\"hilsim\""
		" variableNamingConvention=\"structured\"%s>\n",
		o->n_axes, hs_solver_name(o->solver), o->dt_s,
		ver == 2 ? " numberOfEventIndicators=\"0\"" : "");
	if (ver == 3)
		fprintf(f,
			"  <CoSimulation modelIdentifier=\"" HS_FMU_MODEL_ID "\""
			" canHandleVariableCommunicationStepSize=\"false\""
			" fixedInternalStepSize=\"%.17g\" canGetAndSetFMUState=\"true\""
			" canSerializeFMUState=\"true\" hasEventMode=\"false\"/>\n",
			o->dt_s);
	else
		fputs("  <CoSimulation modelIdentifier=\"" HS_FMU_MODEL_ID "\""
		      " canHandleVariableCommunicationStepSize=\"false\" "
		      "canGetAndSetFMUstate=\"true\""
		      " canSerializeFMUstate=\"true\"/>\n",
		      f);
	write_units(f);
	fputs("  <LogCategories>\n    <Category name=\"logEvents\"/>\n"
	      "    <Category name=\"logStatusError\"/>\n  </LogCategories>\n",
	      f);
	fprintf(f, "  <DefaultExperiment startTime=\"0\" stopTime=\"1\" stepSize=\"%.17g\"/>\n",
		o->dt_s);
	fputs("  <ModelVariables>\n", f);
	for (uint32_t vr = 0; vr < nv; vr++) {
		hs_fmu_var v;
		hs_fmu_var_at(o->n_axes, vr, &v);
		char start[64];
		bool has_start = start_of(o, &v, start, sizeof start);
		const char *cau = causality(v.causality, ver);
		if (ver == 3) {
			fprintf(f,
				"    <%s name=\"%s\" valueReference=\"%u\" causality=\"%s\""
				" variability=\"%s\"",
				type3(v.type), v.name, vr, cau, variability(&v));
			if (has_start)
				fprintf(f, " start=\"%s\"", start);
			if (v.unit)
				fprintf(f, " unit=\"%s\"", v.unit);
		} else {
			fprintf(f,
				"    <ScalarVariable name=\"%s\" valueReference=\"%u\""
				" causality=\"%s\" variability=\"%s\"",
				v.name, vr, cau, variability(&v));
			if (v.causality == HS_FV_PARAMETER || v.causality == HS_FV_STRUCTURAL)
				fputs(" initial=\"exact\"", f);
		}
		if (v.description) {
			fputs(" description=\"", f);
			hs_xml_text(f, v.description);
			fputc('"', f);
		}
		if (ver == 3) {
			fputs("/>\n", f);
			continue;
		}
		fprintf(f, ">\n      <%s", type2(v.type));
		if (has_start)
			fprintf(f, " start=\"%s\"", start);
		if (v.unit)
			fprintf(f, " unit=\"%s\"", v.unit);
		fputs("/>\n    </ScalarVariable>\n", f);
	}
	fputs("  </ModelVariables>\n  <ModelStructure>\n", f);
	if (ver == 2)
		fputs("    <Outputs>\n", f);
	for (int pass = 0; pass < 2; pass++) {
		if (ver == 2 && pass == 1)
			fputs("    </Outputs>\n    <InitialUnknowns>\n", f);
		for (uint32_t vr = 0; vr < nv; vr++) {
			hs_fmu_var v;
			hs_fmu_var_at(o->n_axes, vr, &v);
			if (v.causality != HS_FV_OUTPUT)
				continue;
			if (ver == 3)
				fprintf(f, "    <%s valueReference=\"%u\"",
					pass ? "InitialUnknown" : "Output", vr);
			else
				fprintf(f, "      <Unknown index=\"%u\"", vr + 1);
			if (!pass)
				dependencies(f, &v, ver);
			fputs("/>\n", f);
		}
	}
	if (ver == 2)
		fputs("    </InitialUnknowns>\n", f);
	fputs("  </ModelStructure>\n</fmiModelDescription>\n", f);
	return ferror(f) ? hs_fail(err, HS_ERR_IO, "modelDescription.xml: write error") : HS_OK;
}

/* The start file the FMU reads at instantiation (hs_fmu_model.c). */
static void write_start(FILE *f, const hs_fmu_export_opts *o, const char *token)
{
	fprintf(f, "hilsim-fmu 1\ntoken %s\naxes %u\ndt %a\nset 1 %d\n", token, o->n_axes, o->dt_s,
		(int)o->solver);
	for (size_t k = 0; k < hs_motor_n_keys; k++) {
		double x = hs_motor_key_get(o->motor, k);
		if (hs_motor_keys[k].kind == HS_KEY_DOUBLE)
			fprintf(f, "set %zu %a\n", 2 + k, x);
		else
			fprintf(f, "set %zu %.0f\n", 2 + k, x);
	}
}

/* A memory text (open_memstream) built by fn. */
static char *text_of(void (*fn)(FILE *, const hs_fmu_export_opts *, const char *),
		     const hs_fmu_export_opts *o, const char *token, size_t *len)
{
	char *buf = NULL;
	FILE *f = open_memstream(&buf, len);
	if (!f)
		return NULL;
	fn(f, o, token);
	if (fclose(f)) {
		free(buf);
		return NULL;
	}
	return buf;
}

static void md_fn(FILE *f, const hs_fmu_export_opts *o, const char *token)
{
	hs_err e;
	hs_fmu_write_model_description(f, o, token, &e);
}

static hs_status add_buffer(zip_t *z, const char *name, char *buf, size_t len, hs_err *err)
{
	zip_source_t *s = zip_source_buffer(z, buf, len, 1); /* freed by libzip */
	if (!s || zip_file_add(z, name, s, ZIP_FL_OVERWRITE | ZIP_FL_ENC_UTF_8) < 0) {
		if (s)
			zip_source_free(s);
		else
			free(buf);
		return hs_fail(err, HS_ERR_IO, "%s: %s", name, zip_strerror(z));
	}
	return HS_OK;
}

hs_status hs_fmu_export(const hs_fmu_export_opts *o, const char *out_path, hs_err *err)
{
	if (o->n_axes < 1 || o->n_axes > 16)
		return hs_fail(err, HS_ERR_INVALID, "--axes %u: must be 1..16", o->n_axes);
	if (o->fmi_version != 2 && o->fmi_version != 3)
		return hs_fail(err, HS_ERR_INVALID, "--fmi %d: must be 2 or 3", o->fmi_version);
	if (!(o->dt_s > 0.0) || !isfinite(o->dt_s))
		return hs_fail(err, HS_ERR_INVALID, "--dt %g: must be > 0", o->dt_s);
	hs_discrete d;
	hs_status st = hs_discretize(o->motor, o->solver, o->dt_s, false, &d, err);
	if (st)
		return st;
	if (access(o->so_path, R_OK) != 0)
		return hs_fail(err, HS_ERR_IO, "%s: %s (the FMU binary the build makes)",
			       o->so_path, strerror(errno));

	/* the token: a digest of the start values, so two different exports
	 * never share one */
	size_t len;
	char *start = text_of(write_start, o, "", &len);
	if (!start)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	uint32_t c = hs_crc32_sw(0, (const uint8_t *)start, len);
	free(start);
	char token[64];
	snprintf(token, sizeof token, "{hilsim-motor-%08x-%u-fmi%d}", c, o->n_axes, o->fmi_version);

	int zerr;
	zip_t *z = zip_open(out_path, ZIP_CREATE | ZIP_TRUNCATE, &zerr);
	if (!z) {
		zip_error_t ze;
		zip_error_init_with_code(&ze, zerr);
		st = hs_fail(err, HS_ERR_IO, "%s: %s", out_path, zip_error_strerror(&ze));
		zip_error_fini(&ze);
		return st;
	}
	char *md = text_of(md_fn, o, token, &len);
	st = md ? add_buffer(z, "modelDescription.xml", md, len, err)
		: hs_fail(err, HS_ERR_NOMEM, "out of memory");
	if (!st) {
		char *sv = text_of(write_start, o, token, &len);
		st = sv ? add_buffer(z, "resources/" HS_FMU_START_FILE, sv, len, err)
			: hs_fail(err, HS_ERR_NOMEM, "out of memory");
	}
	if (!st) {
		const char *name = o->fmi_version == 3 ? "binaries/x86_64-linux/" HS_FMU_MODEL_ID
							 ".so"
						       : "binaries/linux64/" HS_FMU_MODEL_ID ".so";
		zip_source_t *s = zip_source_file(z, o->so_path, 0, -1);
		if (!s || zip_file_add(z, name, s, ZIP_FL_OVERWRITE) < 0) {
			if (s)
				zip_source_free(s);
			st = hs_fail(err, HS_ERR_IO, "%s: %s", o->so_path, zip_strerror(z));
		}
	}
	/* an aarch64-linux build beside it (FMI 3 names that platform; FMI 2
	 * has no name for it) */
	char arm[4200];
	const char *slash = strrchr(o->so_path, '/');
	snprintf(arm, sizeof arm, "%.*saarch64-linux/" HS_FMU_MODEL_ID ".so",
		 slash ? (int)(slash - o->so_path + 1) : 0, o->so_path);
	if (!st && o->fmi_version == 3 && access(arm, R_OK) == 0) {
		zip_source_t *s = zip_source_file(z, arm, 0, -1);
		if (!s || zip_file_add(z, "binaries/aarch64-linux/" HS_FMU_MODEL_ID ".so", s,
				       ZIP_FL_OVERWRITE) < 0) {
			if (s)
				zip_source_free(s);
			st = hs_fail(err, HS_ERR_IO, "%s: %s", arm, zip_strerror(z));
		}
	}
	if (st) {
		zip_discard(z);
		return st;
	}
	if (zip_close(z) < 0) {
		st = hs_fail(err, HS_ERR_IO, "%s: %s", out_path, zip_strerror(z));
		zip_discard(z);
	}
	return st;
}
