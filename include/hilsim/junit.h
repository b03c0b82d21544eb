/* JUnit XML, as hilsim test and hilsim campaign write it: cases grouped in
 * suites by their scenario (consecutive cases with the same one). Init
 * time, one report per thread. */
#ifndef HILSIM_JUNIT_H
#define HILSIM_JUNIT_H

#include <stdbool.h>
#include <stddef.h>

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_junit_case {
	char scenario[128], name[256], kind[32], detail[512];
	bool pass, error;
	double seconds;
} hs_junit_case;

typedef struct hs_junit {
	hs_junit_case *r; /* malloc'd: free(r) when done */
	size_t n, cap;
	bool oom; /* a case was lost for want of memory: hs_junit_write refuses */
} hs_junit;

/* Appends a case; false (and rep->oom) when out of memory. */
HS_API bool hs_junit_add(hs_junit *rep, const char *scn, const char *name, const char *kind,
			 bool pass, bool error, const char *detail, double secs);
/* The whole report into path; errors name the file and the errno. */
HS_API hs_status hs_junit_write(const char *path, const hs_junit *rep, hs_err *err);

#ifdef __cplusplus
}
#endif
#endif
