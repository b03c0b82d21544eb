/* JUnit XML (see hilsim/junit.h). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/junit.h"
#include "hs_format.h"

bool hs_junit_add(hs_junit *rep, const char *scn, const char *name, const char *kind, bool pass,
		  bool error, const char *detail, double secs)
{
	if (rep->n == rep->cap) {
		size_t cap = rep->cap ? 2 * rep->cap : 32;
		hs_junit_case *p = realloc(rep->r, cap * sizeof *p);
		if (!p) {
			rep->oom = true;
			return false;
		}
		rep->r = p;
		rep->cap = cap;
	}
	hs_junit_case *r = &rep->r[rep->n++];
	snprintf(r->scenario, sizeof r->scenario, "%s", scn);
	snprintf(r->name, sizeof r->name, "%s", name);
	snprintf(r->kind, sizeof r->kind, "%s", kind);
	snprintf(r->detail, sizeof r->detail, "%s", detail);
	r->pass = pass;
	r->error = error;
	r->seconds = secs;
	return true;
}

hs_status hs_junit_write(const char *path, const hs_junit *rep, hs_err *err)
{
	if (rep->oom)
		return hs_fail(err, HS_ERR_NOMEM, "JUnit %s: out of memory for the report", path);
	FILE *f = fopen(path, "w");
	if (!f)
		return hs_fail(err, HS_ERR_IO, "JUnit %s: cannot open: %s", path, strerror(errno));
	size_t fails = 0, errors = 0;
	for (size_t k = 0; k < rep->n; k++) {
		fails += !rep->r[k].pass && !rep->r[k].error;
		errors += rep->r[k].error;
	}
	fprintf(
	    f,
	    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"hilsim\" tests=\"%zu\" "
	    "failures=\"%zu\" errors=\"%zu\">\n",
	    rep->n, fails, errors);
	for (size_t k = 0; k < rep->n;) {
		size_t j = k, sf = 0, se = 0;
		while (j < rep->n && !strcmp(rep->r[j].scenario, rep->r[k].scenario)) {
			sf += !rep->r[j].pass && !rep->r[j].error;
			se += rep->r[j].error;
			j++;
		}
		fprintf(f, "  <testsuite name=\"");
		hs_xml_text(f, rep->r[k].scenario);
		fprintf(f, "\" tests=\"%zu\" failures=\"%zu\" errors=\"%zu\">\n", j - k, sf, se);
		for (size_t i = k; i < j; i++) {
			const hs_junit_case *r = &rep->r[i];
			fprintf(f, "    <testcase classname=\"");
			hs_xml_text(f, r->scenario);
			fprintf(f, "\" name=\"");
			hs_xml_text(f, r->name);
			fprintf(f, "\" time=\"%.3f\">", r->seconds);
			if (!r->pass) {
				fprintf(f, "\n      <%s type=\"%s\" message=\"",
					r->error ? "error" : "failure", r->kind);
				hs_xml_text(f, r->detail);
				fprintf(f, "\">");
				hs_xml_text(f, r->detail);
				fprintf(f, "</%s>\n    ", r->error ? "error" : "failure");
			} else {
				fprintf(f, "\n      <system-out>");
				hs_xml_text(f, r->detail);
				fprintf(f, "</system-out>\n    ");
			}
			fprintf(f, "</testcase>\n");
		}
		fprintf(f, "  </testsuite>\n");
		k = j;
	}
	fprintf(f, "</testsuites>\n");
	if (ferror(f) | fclose(f))
		return hs_fail(err, HS_ERR_IO, "JUnit %s: cannot write: %s", path, strerror(errno));
	return HS_OK;
}
