/* Any Co-Simulation FMU (FMI 3.0 or 2.0) loaded for hilsim: unzip
 * (libzip), read the modelDescription (libxml2), dlopen the platform
 * binary, one instance. */
#include <ctype.h>
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <inttypes.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <libxml/parser.h>
#include <libxml/tree.h>
#include <zip.h>

#include "../util/hs_parse.h"
#include "api/fmi2.h"
#include "api/fmi3.h"
#include "hilsim/fmu.h"
#include "hs_fmu_host.h"

#define F3(name) name##TYPE name
#define F2(name) name##TYPE name

struct hs_fmu {
	char path[PATH_MAX], dir[1024]; /* dir: short, so dir + an entry fits PATH_MAX */
	int version;
	char *model_name, *model_id, *token;
	double fixed_step_s;
	bool initialized;  /* out of initialization mode: Terminate before FreeInstance */
	bool owns_dir;     /* unpacked it: removes it at close (the helper does not) */
	hs_fmu_host *host; /* the binary in a helper process; NULL: in this one */
	hs_fmu_opts lim;
	hs_fmu_variable *vars;
	size_t n_vars;
	void *dl;
	void *inst;
	/* the log: written by the FMU's calls, on any thread, no allocation */
	char last_log[512];
	uint64_t n_log;
	struct {
		F3(fmi3InstantiateCoSimulation);
		F3(fmi3FreeInstance);
		F3(fmi3EnterInitializationMode);
		F3(fmi3ExitInitializationMode);
		F3(fmi3Reset);
		F3(fmi3DoStep);
		F3(fmi3Terminate);
		F3(fmi3GetFloat64);
		F3(fmi3SetFloat64);
		F3(fmi3GetFloat32);
		F3(fmi3SetFloat32);
		F3(fmi3GetInt32);
		F3(fmi3SetInt32);
		F3(fmi3GetInt64);
		F3(fmi3SetInt64);
		F3(fmi3GetUInt32);
		F3(fmi3SetUInt32);
		F3(fmi3GetBoolean);
		F3(fmi3SetBoolean);
	} f3;
	struct {
		F2(fmi2Instantiate);
		F2(fmi2FreeInstance);
		F2(fmi2SetupExperiment);
		F2(fmi2EnterInitializationMode);
		F2(fmi2ExitInitializationMode);
		F2(fmi2Reset);
		F2(fmi2DoStep);
		F2(fmi2Terminate);
		F2(fmi2GetReal);
		F2(fmi2SetReal);
		F2(fmi2GetInteger);
		F2(fmi2SetInteger);
		F2(fmi2GetBoolean);
		F2(fmi2SetBoolean);
	} f2;
	fmi2CallbackFunctions cb2;
};

/* ---- the log callbacks ---- */

static void keep_log(hs_fmu *f, const char *cat, const char *msg)
{
	snprintf(f->last_log, sizeof f->last_log, "[%s] %s", cat ? cat : "", msg ? msg : "");
	f->n_log++;
}

static void log_fmi3(fmi3InstanceEnvironment env, fmi3Status st, fmi3String cat, fmi3String msg)
{
	(void)st;
	keep_log(env, cat, msg);
}

static void log_fmi2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status st, fmi2String cat,
		     fmi2String fmt, ...)
{
	(void)name, (void)st;
	char msg[400];
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt ? fmt : "", ap);
	va_end(ap);
	keep_log(env, cat, msg);
}

uint64_t hs_fmu_log_count(const hs_fmu *f)
{
	return f->host ? hs_fmu_host_log(f->host, NULL) : f->n_log;
}

const char *hs_fmu_last_log(const hs_fmu *f)
{
	const char *text;
	if (f->host) {
		hs_fmu_host_log(f->host, &text);
		return text;
	}
	return f->last_log;
}

/* ---- unzip ---- */

static int rm_entry(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
	(void)sb, (void)flag, (void)ftw;
	return remove(p);
}

/* An entry stays in the folder: not absolute, no ".." component (a name
 * such as resources/a..b.txt is fine), no backslash (a Windows separator
 * some unzippers honour). */
static bool entry_inside(const char *name)
{
	if (name[0] == '/' || strchr(name, '\\'))
		return false;
	for (const char *p = name; *p;) {
		size_t n = strcspn(p, "/");
		if (n == 2 && p[0] == '.' && p[1] == '.')
			return false;
		p += n + (p[n] == '/');
	}
	return true;
}

/* what: an entry's name, or "its entries"; of: "" or " of all entries together" */
static hs_status too_big(const hs_fmu *f, const char *what, const char *of, uint64_t limit,
			 hs_err *err)
{
	return hs_fail(err, HS_ERR_INVALID,
		       "FMU %s: %s: over the limit of %" PRIu64
		       " %s%s (a bigger FMU you trust: --fmu-max-mb N)",
		       f->path, what, limit >= (1u << 20) ? limit >> 20 : limit,
		       limit >= (1u << 20) ? "MiB" : "entries", of);
}

static hs_status unzip(hs_fmu *f, hs_err *err)
{
	int zerr;
	zip_t *z = zip_open(f->path, ZIP_RDONLY, &zerr);
	if (!z) {
		zip_error_t ze;
		zip_error_init_with_code(&ze, zerr);
		hs_status st = hs_fail(err, HS_ERR_INVALID, "FMU %s: not a readable zip (%s)",
				       f->path, zip_error_strerror(&ze));
		zip_error_fini(&ze);
		return st;
	}
	hs_status st = HS_OK;
	zip_int64_t n = zip_get_num_entries(z, 0);
	uint64_t total = 0;
	if (n < 0 || (uint64_t)n > f->lim.max_entries)
		st = too_big(f, "its entries", "", f->lim.max_entries, err);
	for (zip_int64_t k = 0; !st && k < n; k++) {
		const char *name = zip_get_name(z, (zip_uint64_t)k, 0);
		if (!name)
			continue;
		if (!entry_inside(name)) {
			st = hs_fail(err, HS_ERR_INVALID, "FMU %s: entry '%s' leaves the archive",
				     f->path, name);
			break;
		}
		char out[PATH_MAX];
		if (snprintf(out, sizeof out, "%s/%s", f->dir, name) >= (int)sizeof out) {
			st = hs_fail(err, HS_ERR_INVALID, "FMU %s: entry name too long", f->path);
			break;
		}
		char parent[PATH_MAX];
		snprintf(parent, sizeof parent, "%s", out);
		*strrchr(parent, '/') = '\0'; /* out is f->dir/name: there is a '/' */
		if (!hs_mkdir_p(parent, 0700)) {
			st = hs_fail(err, HS_ERR_IO, "FMU %s: %s: %s", f->path, parent,
				     strerror(errno));
			break;
		}
		size_t len = strlen(name);
		if (len && name[len - 1] == '/')
			continue;
		zip_file_t *zf = zip_fopen_index(z, (zip_uint64_t)k, 0);
		int fd = zf ? open(out, O_WRONLY | O_CREAT | O_TRUNC, 0700) : -1;
		if (!zf || fd < 0) {
			st = hs_fail(err, HS_ERR_IO, "FMU %s: %s: %s", f->path, name,
				     zf ? strerror(errno) : zip_strerror(z));
		} else {
			char buf[65536];
			zip_int64_t r;
			uint64_t size = 0;
			bool xml = !strcmp(name, "modelDescription.xml");
			uint64_t entry_max = xml ? f->lim.max_xml_bytes : f->lim.max_entry_bytes;
			/* counted as written: the sizes the zip declares may lie */
			while (!st && (r = zip_fread(zf, buf, sizeof buf)) > 0) {
				size += (uint64_t)r;
				total += (uint64_t)r;
				if (size > entry_max)
					st = too_big(f, name, "", entry_max, err);
				else if (total > f->lim.max_total_bytes)
					st = too_big(f, name, " of all entries together",
						     f->lim.max_total_bytes, err);
				else if (write(fd, buf, (size_t)r) != r)
					r = -1;
				if (r < 0)
					break;
			}
			if (!st && r < 0)
				st = hs_fail(err, HS_ERR_IO, "FMU %s: %s: cannot extract", f->path,
					     name);
		}
		if (fd >= 0)
			close(fd);
		if (zf)
			zip_fclose(zf);
	}
	zip_discard(z);
	return st;
}

/* ---- modelDescription.xml ---- */

static char *attr(xmlNode *n, const char *name)
{
	xmlChar *v = xmlGetProp(n, (const xmlChar *)name);
	if (!v)
		return NULL;
	char *s = strdup((const char *)v);
	xmlFree(v);
	return s;
}

static xmlNode *child(xmlNode *n, const char *name)
{
	for (xmlNode *c = n ? n->children : NULL; c; c = c->next)
		if (c->type == XML_ELEMENT_NODE && strcmp((const char *)c->name, name) == 0)
			return c;
	return NULL;
}

static hs_fmu_vtype vtype(const char *t)
{
	static const struct {
		const char *name;
		hs_fmu_vtype t;
	} map[] = {{"Float64", HS_FMU_FLOAT64}, {"Real", HS_FMU_FLOAT64},
		   {"Float32", HS_FMU_FLOAT32}, {"Int32", HS_FMU_INT32},
		   {"Integer", HS_FMU_INT32},   {"Int64", HS_FMU_INT64},
		   {"UInt32", HS_FMU_UINT32},   {"Boolean", HS_FMU_BOOLEAN}};
	for (size_t k = 0; k < sizeof map / sizeof map[0]; k++)
		if (strcmp(t, map[k].name) == 0)
			return map[k].t;
	return HS_FMU_OTHER;
}

static hs_status add_var(hs_fmu *f, xmlNode *n, xmlNode *typed, hs_err *err)
{
	hs_fmu_variable *v = realloc(f->vars, (f->n_vars + 1) * sizeof *v);
	if (!v)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	f->vars = v;
	v = &f->vars[f->n_vars];
	memset(v, 0, sizeof *v);
	v->name = attr(n, "name");
	char *vr = attr(n, "valueReference");
	char *cau = attr(n, "causality"), *var = attr(n, "variability");
	char *start = attr(typed, "start");
	snprintf(v->type_name, sizeof v->type_name, "%s", (const char *)typed->name);
	v->type = vtype(v->type_name);
	snprintf(v->causality, sizeof v->causality, "%s", cau ? cau : "local");
	snprintf(v->variability, sizeof v->variability, "%s", var ? var : "continuous");
	char *end = NULL;
	unsigned long r = vr ? strtoul(vr, &end, 10) : 0;
	bool ok = v->name && vr && end && !*end && r <= UINT32_MAX;
	v->vr = (uint32_t)r;
	if (start) {
		v->has_start = true;
		v->start = strcmp(start, "true") == 0 ? 1.0 : strtod(start, NULL);
	}
	free(vr), free(cau), free(var), free(start);
	f->n_vars++;
	if (!ok)
		return hs_fail(err, HS_ERR_INVALID,
			       "FMU %s: modelDescription.xml line %d: a variable without a name or "
			       "a valid valueReference",
			       f->path, (int)xmlGetLineNo(n));
	return HS_OK;
}

static bool has_doctype(const char *path)
{
	FILE *x = fopen(path, "r");
	if (!x)
		return false;
	char buf[65536 + 16];
	size_t keep = 0, r;
	bool found = false;
	while (!found && (r = fread(buf + keep, 1, sizeof buf - 1 - keep, x)) > 0) {
		size_t n = keep + r;
		buf[n] = '\0';
		for (size_t k = 0; k + 9 <= n && !found; k++)
			found = !memcmp(buf + k, "<!DOCTYPE", 9) || !memcmp(buf + k, "<!ENTITY", 8);
		keep = n < 9 ? n : 9; /* a word cut between two reads */
		memmove(buf, buf + n - keep, keep);
	}
	fclose(x);
	return found;
}

/* A C identifier, as FMI requires of modelIdentifier: it names the
 * binary, and "../../x" would have dlopened a library outside the FMU. */
static bool c_name(const char *s)
{
	if (!s || !(isalpha((unsigned char)*s) || *s == '_'))
		return false;
	for (; *s; s++)
		if (!(isalnum((unsigned char)*s) || *s == '_'))
			return false;
	return true;
}

static int cmp_var_name(const void *a, const void *b)
{
	return strcmp((*(const hs_fmu_variable *const *)a)->name,
		      (*(const hs_fmu_variable *const *)b)->name);
}

/* Two variables of one name: a map could bind either. */
static hs_status unique_names(hs_fmu *f, hs_err *err)
{
	const hs_fmu_variable **v = malloc((f->n_vars + 1) * sizeof *v);
	if (!v)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	for (size_t k = 0; k < f->n_vars; k++)
		v[k] = &f->vars[k];
	qsort(v, f->n_vars, sizeof *v, cmp_var_name);
	hs_status st = HS_OK;
	for (size_t k = 1; k < f->n_vars && !st; k++)
		if (!strcmp(v[k]->name, v[k - 1]->name))
			st = hs_fail(err, HS_ERR_INVALID,
				     "FMU %s: modelDescription.xml: two variables named %s",
				     f->path, v[k]->name);
	free(v);
	return st;
}

static hs_status read_xml(hs_fmu *f, hs_err *err)
{
	char md[PATH_MAX];
	snprintf(md, sizeof md, "%s/modelDescription.xml", f->dir);
	if (access(md, R_OK) != 0)
		return hs_fail(err, HS_ERR_INVALID,
			       "FMU %s: no modelDescription.xml in the archive", f->path);
	/* FMI's schema has no DTD: a DOCTYPE can only declare entities, which
	 * expand (quadratically, in attributes) past any time bound */
	if (has_doctype(md)) {
		return hs_fail(err, HS_ERR_INVALID,
			       "FMU %s: modelDescription.xml has a <!DOCTYPE> (entity "
			       "declarations): FMI's schema has none, hilsim reads none",
			       f->path);
	}
	xmlDoc *doc =
	    xmlReadFile(md, NULL, XML_PARSE_NONET | XML_PARSE_NOERROR | XML_PARSE_NOWARNING);
	if (!doc) {
		const xmlError *e = xmlGetLastError();
		return hs_fail(err, HS_ERR_INVALID,
			       "FMU %s: modelDescription.xml line %d: not well-formed XML (%s)",
			       f->path, e ? e->line : 0, e && e->message ? e->message : "?");
	}
	hs_status st = HS_OK;
	xmlNode *root = xmlDocGetRootElement(doc);
	char *ver = root ? attr(root, "fmiVersion") : NULL;
	if (!root || strcmp((const char *)root->name, "fmiModelDescription") != 0 || !ver) {
		st = hs_fail(err, HS_ERR_INVALID,
			     "FMU %s: modelDescription.xml has no fmiModelDescription with an "
			     "fmiVersion",
			     f->path);
		goto out;
	}
	f->version = strncmp(ver, "3.", 2) == 0 ? 3 : strncmp(ver, "2.", 2) == 0 ? 2 : 0;
	if (!f->version) {
		st = hs_fail(err, HS_ERR_INVALID,
			     "FMU %s: fmiVersion %s: hilsim imports FMI 3.0 and 2.0", f->path, ver);
		goto out;
	}
	f->model_name = attr(root, "modelName");
	f->token = attr(root, f->version == 3 ? "instantiationToken" : "guid");
	xmlNode *cs = child(root, "CoSimulation");
	if (!cs) {
		st =
		    hs_fail(err, HS_ERR_INVALID,
			    "FMU %s: no CoSimulation interface%s; hilsim steps Co-Simulation FMUs "
			    "only",
			    f->path, child(root, "ModelExchange") ? " (it is Model Exchange)" : "");
		goto out;
	}
	f->model_id = attr(cs, "modelIdentifier");
	char *fs = attr(cs, "fixedInternalStepSize");
	bool fs_ok = !fs || (hs_parse_double(fs, &f->fixed_step_s) == HS_OK && f->fixed_step_s > 0);
	if (!fs_ok)
		st = hs_fail(err, HS_ERR_INVALID,
			     "FMU %s: modelDescription.xml line %d: fixedInternalStepSize=\"%s\": "
			     "not a number > 0",
			     f->path, (int)xmlGetLineNo(cs), fs);
	free(fs);
	if (st)
		goto out;
	if (!f->model_id || !f->token) {
		st = hs_fail(err, HS_ERR_INVALID, "FMU %s: no modelIdentifier or %s", f->path,
			     f->version == 3 ? "instantiationToken" : "guid");
		goto out;
	}
	if (!c_name(f->model_id)) {
		st = hs_fail(err, HS_ERR_INVALID,
			     "FMU %s: modelIdentifier=\"%s\": not a C identifier, as FMI requires "
			     "(it names the binary)",
			     f->path, f->model_id);
		goto out;
	}
	xmlNode *mv = child(root, "ModelVariables");
	for (xmlNode *n = mv ? mv->children : NULL; !st && n; n = n->next) {
		if (n->type != XML_ELEMENT_NODE)
			continue;
		xmlNode *typed = n;
		if (f->version == 2) {
			typed = NULL;
			for (xmlNode *c = n->children; c && !typed; c = c->next)
				if (c->type == XML_ELEMENT_NODE)
					typed = c;
			if (!typed)
				continue;
		}
		st = add_var(f, n, typed, err);
	}
	if (!st)
		st = unique_names(f, err);
out:
	free(ver);
	xmlFreeDoc(doc);
	return st;
}

/* ---- the binary ---- */

static hs_status load_binary(hs_fmu *f, hs_err *err)
{
	const char *plat = f->version == 3 ? "x86_64-linux" : "linux64";
	char so[PATH_MAX];
	snprintf(so, sizeof so, "%s/binaries/%s/%s.so", f->dir, plat, f->model_id);
	if (access(so, R_OK) != 0) {
		char have[256] = "", d[1100];
		snprintf(d, sizeof d, "%s/binaries", f->dir);
		/* name the platforms it has */
		const char *cands[] = {"x86_64-linux",   "linux64",        "aarch64-linux",
				       "win64",          "x86_64-windows", "darwin64",
				       "aarch64-darwin", "x86_64-darwin"};
		for (size_t k = 0; k < sizeof cands / sizeof cands[0]; k++) {
			char p[PATH_MAX];
			snprintf(p, sizeof p, "%s/%s", d, cands[k]);
			if (access(p, F_OK) == 0)
				snprintf(have + strlen(have), sizeof have - strlen(have), "%s%s",
					 have[0] ? ", " : "", cands[k]);
		}
		return hs_fail(
		    err, HS_ERR_INVALID,
		    "FMU %s: no binary for this platform (binaries/%s/%s.so); it has: %s", f->path,
		    plat, f->model_id, have[0] ? have : "none");
	}
	f->dl = dlopen(so, RTLD_NOW | RTLD_LOCAL);
	if (!f->dl)
		return hs_fail(err, HS_ERR_INVALID, "FMU %s: dlopen: %s", f->path, dlerror());
#define SYM(tab, name)                                                                             \
	do {                                                                                       \
		*(void **)(&f->tab.name) = dlsym(f->dl, #name);                                    \
		if (!f->tab.name)                                                                  \
			return hs_fail(err, HS_ERR_INVALID, "FMU %s: the binary has no symbol %s", \
				       f->path, #name);                                            \
	} while (0)
	if (f->version == 3) {
		SYM(f3, fmi3InstantiateCoSimulation);
		SYM(f3, fmi3FreeInstance);
		SYM(f3, fmi3EnterInitializationMode);
		SYM(f3, fmi3ExitInitializationMode);
		SYM(f3, fmi3Reset);
		SYM(f3, fmi3DoStep);
		SYM(f3, fmi3Terminate);
		SYM(f3, fmi3GetFloat64);
		SYM(f3, fmi3SetFloat64);
		SYM(f3, fmi3GetFloat32);
		SYM(f3, fmi3SetFloat32);
		SYM(f3, fmi3GetInt32);
		SYM(f3, fmi3SetInt32);
		SYM(f3, fmi3GetInt64);
		SYM(f3, fmi3SetInt64);
		SYM(f3, fmi3GetUInt32);
		SYM(f3, fmi3SetUInt32);
		SYM(f3, fmi3GetBoolean);
		SYM(f3, fmi3SetBoolean);
	} else {
		SYM(f2, fmi2Instantiate);
		SYM(f2, fmi2FreeInstance);
		SYM(f2, fmi2SetupExperiment);
		SYM(f2, fmi2EnterInitializationMode);
		SYM(f2, fmi2ExitInitializationMode);
		SYM(f2, fmi2Reset);
		SYM(f2, fmi2DoStep);
		SYM(f2, fmi2Terminate);
		SYM(f2, fmi2GetReal);
		SYM(f2, fmi2SetReal);
		SYM(f2, fmi2GetInteger);
		SYM(f2, fmi2SetInteger);
		SYM(f2, fmi2GetBoolean);
		SYM(f2, fmi2SetBoolean);
	}
#undef SYM
	return HS_OK;
}

static hs_status instantiate(hs_fmu *f, hs_err *err)
{
	char res[PATH_MAX + 16];
	if (f->version == 3) {
		snprintf(res, sizeof res, "%s/resources/", f->dir);
		f->inst =
		    f->f3.fmi3InstantiateCoSimulation("hilsim", f->token, res, false, false, false,
						      false, NULL, 0, f, log_fmi3, NULL);
	} else {
		snprintf(res, sizeof res, "file://%s/resources", f->dir);
		fmi2CallbackFunctions cb = {.logger = log_fmi2,
					    .allocateMemory = calloc,
					    .freeMemory = free,
					    .componentEnvironment = f};
		memcpy(&f->cb2, &cb, sizeof cb);
		f->inst = f->f2.fmi2Instantiate("hilsim", fmi2CoSimulation, f->token, res, &f->cb2,
						fmi2False, fmi2False);
	}
	if (!f->inst)
		return hs_fail(err, HS_ERR_INVALID, "FMU %s: %s returned NULL%s%s", f->path,
			       f->version == 3 ? "fmi3InstantiateCoSimulation" : "fmi2Instantiate",
			       f->last_log[0] ? ": " : "", f->last_log);
	return HS_OK;
}

void hs_fmu_opts_defaults(hs_fmu_opts *l)
{
	*l = (hs_fmu_opts){.in_process = false,
			   .call_timeout_s = 10.0,
			   .max_total_bytes = 256u << 20,
			   .max_entry_bytes = 256u << 20,
			   .max_entries = 10000,
			   .max_xml_bytes = 16u << 20};
}

void hs_fmu_opts_raise(hs_fmu_opts *l, uint64_t mib)
{
	uint64_t b = mib << 20;
	if (l->max_total_bytes < b)
		l->max_total_bytes = b;
	if (l->max_entry_bytes < b)
		l->max_entry_bytes = b;
	if (l->max_xml_bytes < b)
		l->max_xml_bytes = b;
	if (l->max_entries < mib * 40) /* one per 25 kB */
		l->max_entries = mib * 40;
}

hs_status hs_fmu_open(const char *path, hs_fmu **out, hs_err *err)
{
	return hs_fmu_open_opts(path, NULL, out, err);
}

hs_status hs_fmu_open_opts(const char *path, const hs_fmu_opts *lim, hs_fmu **out, hs_err *err)
{
	*out = NULL;
	hs_fmu *f = calloc(1, sizeof *f);
	if (!f)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	if (lim)
		f->lim = *lim;
	else
		hs_fmu_opts_defaults(&f->lim);
	snprintf(f->path, sizeof f->path, "%s", path);
	hs_status st;
	if (access(path, R_OK) != 0) {
		st = hs_fail(err, HS_ERR_IO, "FMU %s: %s", path, strerror(errno));
		goto fail;
	}
	const char *tmp = getenv("TMPDIR");
	snprintf(f->dir, sizeof f->dir, "%s/hilsim-fmu-XXXXXX", tmp && *tmp ? tmp : "/tmp");
	if (!mkdtemp(f->dir)) {
		st = hs_fail(err, HS_ERR_IO, "%s: %s", f->dir, strerror(errno));
		f->dir[0] = '\0';
		goto fail;
	}
	f->owns_dir = true;
	if ((st = unzip(f, err)) || (st = read_xml(f, err)))
		goto fail;
	if (f->lim.in_process)
		st = (st = load_binary(f, err)) ? st : instantiate(f, err);
	else
		st = hs_fmu_host_start(f->path, f->dir,
				       f->version == 3 ? "fmi3InstantiateCoSimulation"
						       : "fmi2Instantiate",
				       f->lim.call_timeout_s, &f->host, err);
	if (st)
		goto fail;
	*out = f;
	return HS_OK;
fail:
	hs_fmu_close(f);
	return st;
}

hs_status hs_fmu_open_unpacked(const char *path, const char *dir, hs_fmu **out, hs_err *err)
{
	*out = NULL;
	hs_fmu *f = calloc(1, sizeof *f);
	if (!f)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	hs_fmu_opts_defaults(&f->lim);
	snprintf(f->path, sizeof f->path, "%s", path);
	snprintf(f->dir, sizeof f->dir, "%s", dir);
	hs_status st;
	if ((st = read_xml(f, err)) || (st = load_binary(f, err)) || (st = instantiate(f, err))) {
		hs_fmu_close(f);
		return st;
	}
	*out = f;
	return HS_OK;
}

void hs_fmu_close(hs_fmu *f)
{
	if (!f)
		return;
	hs_fmu_host_stop(f->host); /* the helper terminates and frees its instance */
	if (f->inst) {
		/* the standard's order: Terminate once out of initialization, then free */
		if (f->initialized)
			f->version == 3 ? (void)f->f3.fmi3Terminate(f->inst)
					: (void)f->f2.fmi2Terminate(f->inst);
		if (f->version == 3)
			f->f3.fmi3FreeInstance(f->inst);
		else
			f->f2.fmi2FreeInstance(f->inst);
	}
	if (f->dl)
		dlclose(f->dl);
	if (f->dir[0] && f->owns_dir)
		nftw(f->dir, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
	for (size_t k = 0; k < f->n_vars; k++)
		free(f->vars[k].name);
	free(f->vars);
	free(f->model_name);
	free(f->model_id);
	free(f->token);
	free(f);
}

int hs_fmu_version(const hs_fmu *f)
{
	return f->version;
}

const char *hs_fmu_path(const hs_fmu *f)
{
	return f->path;
}

const char *hs_fmu_dir(const hs_fmu *f)
{
	return f->dir;
}

const char *hs_fmu_model_name(const hs_fmu *f)
{
	return f->model_name ? f->model_name : f->model_id;
}

size_t hs_fmu_variable_count(const hs_fmu *f)
{
	return f->n_vars;
}

const hs_fmu_variable *hs_fmu_variable_at(const hs_fmu *f, size_t i)
{
	return i < f->n_vars ? &f->vars[i] : NULL;
}

const hs_fmu_variable *hs_fmu_find(const hs_fmu *f, const char *name)
{
	for (size_t k = 0; k < f->n_vars; k++)
		if (f->vars[k].name && strcmp(f->vars[k].name, name) == 0)
			return &f->vars[k];
	return NULL;
}

double hs_fmu_fixed_step_s(const hs_fmu *f)
{
	return f->fixed_step_s;
}

/* ---- calls ---- */

static const char *status_name(int s)
{
	static const char *names[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
	return s >= 0 && s < 6 ? names[s] : "?";
}

/* Warning passes; Discard and worse fail, naming the call. */
static hs_status check(hs_fmu *f, int s, const char *call, const char *what, hs_err *err)
{
	if (s == 0 || s == 1)
		return HS_OK;
	return hs_fail(err, HS_ERR_INVALID, "FMU %s: fmi%d%s%s%s returned fmi%d%s%s%s", f->path,
		       f->version, call, what ? " of " : "", what ? what : "", f->version,
		       status_name(s), f->last_log[0] ? ": " : "", f->last_log);
}

hs_status hs_fmu_enter_init(hs_fmu *f, double t0, hs_err *err)
{
	if (f->host)
		return hs_fmu_host_call(f->host, &(hs_host_call){.op = HS_HOST_ENTER_INIT, .t = t0},
					"EnterInitializationMode", err);
	int s;
	if (f->version == 3) {
		s = f->f3.fmi3EnterInitializationMode(f->inst, false, 0.0, t0, false, 0.0);
	} else {
		s = f->f2.fmi2SetupExperiment(f->inst, fmi2False, 0.0, t0, fmi2False, 0.0);
		if (s <= 1)
			s = f->f2.fmi2EnterInitializationMode(f->inst);
	}
	return check(f, s, "EnterInitializationMode", NULL, err);
}

hs_status hs_fmu_exit_init(hs_fmu *f, hs_err *err)
{
	if (f->host)
		return hs_fmu_host_call(f->host, &(hs_host_call){.op = HS_HOST_EXIT_INIT},
					"ExitInitializationMode", err);
	int s = f->version == 3 ? (int)f->f3.fmi3ExitInitializationMode(f->inst)
				: (int)f->f2.fmi2ExitInitializationMode(f->inst);
	f->initialized = s <= 1;
	return check(f, s, "ExitInitializationMode", NULL, err);
}

hs_status hs_fmu_reset(hs_fmu *f, hs_err *err)
{
	if (f->host)
		return hs_fmu_host_call(f->host, &(hs_host_call){.op = HS_HOST_RESET}, "Reset",
					err);
	int s = f->version == 3 ? (int)f->f3.fmi3Reset(f->inst) : (int)f->f2.fmi2Reset(f->inst);
	f->initialized = false; /* Reset returns it to the instantiated state */
	return check(f, s, "Reset", NULL, err);
}

hs_status hs_fmu_do_step(hs_fmu *f, double t, double h, hs_err *err)
{
	if (f->host)
		return hs_fmu_host_call(f->host,
					&(hs_host_call){.op = HS_HOST_DO_STEP, .t = t, .h = h},
					f->version == 3 ? "fmi3DoStep" : "fmi2DoStep", err);
	int s;
	if (f->version == 3) {
		bool ev, term, early;
		double last;
		term = false;
		s = f->f3.fmi3DoStep(f->inst, t, h, true, &ev, &term, &early, &last);
		if (s <= 1 && term)
			return hs_fail(
			    err, HS_ERR_INVALID,
			    "FMU %s: fmi3DoStep at t = %.9g s set terminateSimulation: the "
			    "FMU ended the simulation%s%s",
			    f->path, t, f->last_log[0] ? ": " : "", f->last_log);
	} else {
		s = f->f2.fmi2DoStep(f->inst, t, h, fmi2True);
	}
	return check(f, s, "DoStep", NULL, err);
}

hs_status hs_fmu_set(hs_fmu *f, const hs_fmu_variable *v, double x, hs_err *err)
{
	if (f->host)
		return hs_fmu_host_set(f->host, v->vr, (int)v->type, x, err);
	const fmi3ValueReference vr = v->vr;
	int s = 3;
	if (f->version == 2) {
		const fmi2ValueReference r2 = v->vr;
		fmi2Integer i = (fmi2Integer)x;
		fmi2Boolean b = x != 0.0 ? fmi2True : fmi2False;
		s = v->type == HS_FMU_FLOAT64   ? f->f2.fmi2SetReal(f->inst, &r2, 1, &x)
		    : v->type == HS_FMU_INT32   ? f->f2.fmi2SetInteger(f->inst, &r2, 1, &i)
		    : v->type == HS_FMU_BOOLEAN ? f->f2.fmi2SetBoolean(f->inst, &r2, 1, &b)
						: 3;
	} else {
		switch (v->type) {
		case HS_FMU_FLOAT64: s = f->f3.fmi3SetFloat64(f->inst, &vr, 1, &x, 1); break;
		case HS_FMU_FLOAT32: {
			float y = (float)x;
			s = f->f3.fmi3SetFloat32(f->inst, &vr, 1, &y, 1);
			break;
		}
		case HS_FMU_INT32: {
			int32_t y = (int32_t)x;
			s = f->f3.fmi3SetInt32(f->inst, &vr, 1, &y, 1);
			break;
		}
		case HS_FMU_INT64: {
			int64_t y = (int64_t)x;
			s = f->f3.fmi3SetInt64(f->inst, &vr, 1, &y, 1);
			break;
		}
		case HS_FMU_UINT32: {
			uint32_t y = (uint32_t)x;
			s = f->f3.fmi3SetUInt32(f->inst, &vr, 1, &y, 1);
			break;
		}
		case HS_FMU_BOOLEAN: {
			bool y = x != 0.0;
			s = f->f3.fmi3SetBoolean(f->inst, &vr, 1, &y, 1);
			break;
		}
		default: break;
		}
	}
	return check(f, s, "Set", v->name, err);
}

hs_status hs_fmu_get_i64(hs_fmu *f, const hs_fmu_variable *v, int64_t *x, hs_err *err)
{
	if (f->host) {
		double unused;
		return hs_fmu_host_get(f->host, v->vr, (int)v->type, true, &unused, x, err);
	}
	const fmi3ValueReference vr = v->vr;
	int s = 3;
	if (f->version == 2) {
		const fmi2ValueReference r2 = v->vr;
		fmi2Integer i = 0;
		fmi2Boolean b = 0;
		if (v->type == HS_FMU_INT32)
			s = f->f2.fmi2GetInteger(f->inst, &r2, 1, &i), *x = i;
		else if (v->type == HS_FMU_BOOLEAN)
			s = f->f2.fmi2GetBoolean(f->inst, &r2, 1, &b), *x = b != 0;
	} else if (v->type == HS_FMU_INT64) {
		s = f->f3.fmi3GetInt64(f->inst, &vr, 1, x, 1);
	} else if (v->type == HS_FMU_INT32) {
		int32_t y = 0;
		s = f->f3.fmi3GetInt32(f->inst, &vr, 1, &y, 1);
		*x = y;
	} else if (v->type == HS_FMU_UINT32) {
		uint32_t y = 0;
		s = f->f3.fmi3GetUInt32(f->inst, &vr, 1, &y, 1);
		*x = y;
	} else if (v->type == HS_FMU_BOOLEAN) {
		bool y = false;
		s = f->f3.fmi3GetBoolean(f->inst, &vr, 1, &y, 1);
		*x = y;
	}
	return check(f, s, "Get", v->name, err);
}

hs_status hs_fmu_get(hs_fmu *f, const hs_fmu_variable *v, double *x, hs_err *err)
{
	if (f->host) {
		int64_t unused;
		return hs_fmu_host_get(f->host, v->vr, (int)v->type, false, x, &unused, err);
	}
	const fmi3ValueReference vr = v->vr;
	if (v->type == HS_FMU_FLOAT64) {
		int s;
		if (f->version == 2) {
			const fmi2ValueReference r2 = v->vr;
			s = f->f2.fmi2GetReal(f->inst, &r2, 1, x);
		} else {
			s = f->f3.fmi3GetFloat64(f->inst, &vr, 1, x, 1);
		}
		return check(f, s, "Get", v->name, err);
	}
	if (v->type == HS_FMU_FLOAT32 && f->version == 3) {
		float y = 0;
		int s = f->f3.fmi3GetFloat32(f->inst, &vr, 1, &y, 1);
		*x = y;
		return check(f, s, "Get", v->name, err);
	}
	int64_t i = 0;
	hs_status st = hs_fmu_get_i64(f, v, &i, err);
	*x = (double)i;
	return st;
}
