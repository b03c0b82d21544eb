/* OUT/ID/result.json through libjansson (see hilsim/run_result.h). */
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "hilsim/run_result.h"

static const char *const statuses[] = {"pass", "fail", "error", "timeout", "crash", "inconclusive"};

/* s as a JSON string; a message may carry bytes from a file that are not
 * UTF-8, which JSON cannot hold: those become '?' */
static json_t *str(const char *s)
{
	json_t *j = json_string(s ? s : "");
	if (j)
		return j;
	char buf[4096];
	size_t n = 0;
	for (; *s && n + 1 < sizeof buf; s++)
		buf[n++] = (unsigned char)*s < 0x80 ? *s : '?';
	buf[n] = '\0';
	return json_string(buf);
}

static json_t *assertions(const hs_scenario *s, const hs_scenario_result *res)
{
	json_t *a = json_array();
	for (int k = 0; a && s && res && res->ran && k < s->n_asserts; k++) {
		double m = res->assertion[k].measured;
		json_array_append_new(
		    a, json_pack("{s:o, s:b, s:f, s:o}", "name", str(s->assertion[k].name), "pass",
				 res->assertion[k].pass, "measured", isfinite(m) ? m : 0.0,
				 "detail", str(res->assertion[k].detail)));
	}
	return a;
}

bool hs_run_result_write(const char *dir, const hs_run_line *r, const char *name,
			 const char *status, double seconds, const char *error, const char *faults,
			 const char *command, const hs_scenario *s, const hs_scenario_result *res)
{
	json_t *sets = json_array();
	for (int k = 0; sets && k < r->n_sets; k++)
		json_array_append_new(sets, str(r->set[k]));
	json_t *j = json_pack(
	    "{s:I, s:o, s:o, s:I, s:o, s:s, s:f, s:o, s:o, s:o, s:o}", "id", (json_int_t)r->id,
	    "scenario", str(r->scenario), "name", str(name), "seed", (json_int_t)r->seed, "sets",
	    sets, "status", status, "seconds", round(seconds * 1e3) / 1e3, "error", str(error),
	    "faults", str(faults), "command", str(command), "assertions", assertions(s, res));
	if (!j) {
		errno = ENOMEM;
		return false;
	}
	char path[PATH_MAX], tmp[PATH_MAX + 8];
	snprintf(path, sizeof path, "%s/result.json", dir);
	snprintf(tmp, sizeof tmp, "%s.tmp", path);
	int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	bool ok =
	    fd >= 0 &&
	    json_dumpfd(j, fd, JSON_INDENT(2) | JSON_REAL_PRECISION(9) | JSON_ENSURE_ASCII) == 0 &&
	    write(fd, "\n", 1) == 1 && fsync(fd) == 0;
	int saved = errno;
	if (fd >= 0 && close(fd) != 0 && ok) {
		saved = errno;
		ok = false;
	}
	json_decref(j);
	/* rename last: a crash before it leaves no result, never half of one */
	if (ok && rename(tmp, path) != 0) {
		saved = errno;
		ok = false;
	}
	if (!ok)
		unlink(tmp);
	errno = saved;
	return ok;
}

static bool damaged(char *why, size_t cap, const char *fmt, const char *what)
{
	snprintf(why, cap, fmt, what);
	return false;
}

/* j is run r's own result, every key of its type: else why says what. */
static bool check(json_t *j, const hs_run_line *r, char *why, size_t cap)
{
	json_t *id = json_object_get(j, "id"), *seed = json_object_get(j, "seed"),
	       *sets = json_object_get(j, "sets");
	const char *scenario = json_string_value(json_object_get(j, "scenario"));
	if (!json_is_integer(id) || (uint64_t)json_integer_value(id) != r->id)
		return damaged(why, cap, "%s", "its \"id\" is not the run's");
	if (!json_is_integer(seed) || (uint64_t)json_integer_value(seed) != r->seed)
		return damaged(why, cap, "%s", "its \"seed\" is not the run's");
	if (!scenario || strcmp(scenario, r->scenario))
		return damaged(why, cap, "%s", "its \"scenario\" is not the run's");
	if (!json_is_array(sets) || json_array_size(sets) != (size_t)r->n_sets)
		return damaged(why, cap, "%s", "its \"sets\" are not the run's");
	for (int k = 0; k < r->n_sets; k++) {
		const char *v = json_string_value(json_array_get(sets, (size_t)k));
		if (!v || strcmp(v, r->set[k]))
			return damaged(why, cap, "%s", "its \"sets\" are not the run's");
	}
	static const char *const strings[] = {"name", "status", "error", "faults", "command"};
	for (size_t k = 0; k < sizeof strings / sizeof *strings; k++)
		if (!json_is_string(json_object_get(j, strings[k])))
			return damaged(why, cap, "\"%s\" is missing or not a string", strings[k]);
	const char *status = json_string_value(json_object_get(j, "status"));
	bool known = false;
	for (size_t k = 0; k < sizeof statuses / sizeof *statuses; k++)
		known |= !strcmp(status, statuses[k]);
	if (!known)
		return damaged(why, cap, "%s",
			       "its \"status\" is none of pass, fail, error, "
			       "timeout, crash, inconclusive");
	if (!json_is_number(json_object_get(j, "seconds")))
		return damaged(why, cap, "\"%s\" is missing or not a number", "seconds");
	json_t *a = json_object_get(j, "assertions"), *e;
	size_t k;
	if (!json_is_array(a))
		return damaged(why, cap, "\"%s\" is missing or not an array", "assertions");
	json_array_foreach(a, k, e)
	{
		if (!json_is_string(json_object_get(e, "name")) ||
		    !json_is_boolean(json_object_get(e, "pass")) ||
		    !json_is_number(json_object_get(e, "measured")) ||
		    !json_is_string(json_object_get(e, "detail")))
			return damaged(why, cap, "%s",
				       "an assertion lacks name, pass, measured or "
				       "detail");
	}
	return true;
}

static void copy(char *dst, size_t cap, json_t *j, const char *key)
{
	snprintf(dst, cap, "%s", json_string_value(json_object_get(j, key)));
}

hs_run_result_state hs_run_result_read(const char *out_dir, const hs_run_line *r,
				       hs_run_result *out, char *why, size_t why_cap)
{
	char path[PATH_MAX];
	snprintf(path, sizeof path, "%s/%" PRIu64 "/result.json", out_dir, r->id);
	if (access(path, F_OK) != 0)
		return HS_RUN_RESULT_MISSING;
	json_error_t e;
	json_t *j = json_load_file(path, JSON_REJECT_DUPLICATES, &e);
	if (!j) {
		snprintf(why, why_cap, "line %d: %s", e.line, e.text);
		return HS_RUN_RESULT_DAMAGED;
	}
	bool ok = json_is_object(j) ? check(j, r, why, why_cap)
				    : damaged(why, why_cap, "%s", "not a JSON object");
	if (ok && out) {
		memset(out, 0, sizeof *out);
		copy(out->name, sizeof out->name, j, "name");
		copy(out->status, sizeof out->status, j, "status");
		copy(out->faults, sizeof out->faults, j, "faults");
		copy(out->error, sizeof out->error, j, "error");
		copy(out->command, sizeof out->command, j, "command");
		out->seconds = json_number_value(json_object_get(j, "seconds"));
		json_t *a = json_object_get(j, "assertions"), *x;
		size_t k;
		json_array_foreach(a, k, x) if (!json_is_true(json_object_get(x, "pass")))
		{
			copy(out->why, sizeof out->why, x, "detail");
			break;
		}
		if (!out->why[0])
			snprintf(out->why, sizeof out->why, "%s", out->error);
	}
	json_decref(j);
	return ok ? HS_RUN_RESULT_OK : HS_RUN_RESULT_DAMAGED;
}
