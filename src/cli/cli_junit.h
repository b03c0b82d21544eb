/* JUnit XML, as hilsim test and hilsim campaign write it: cases grouped in
 * suites by their scenario (consecutive cases with the same one). */
#ifndef HS_CLI_JUNIT_H
#define HS_CLI_JUNIT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

typedef struct hs_junit_case {
	char scenario[128], name[256], kind[32], detail[512];
	bool pass, error;
	double seconds;
} hs_junit_case;

typedef struct hs_junit {
	hs_junit_case *r;
	size_t n, cap;
} hs_junit;

/* Appends a case (exits on out of memory). */
void hs_junit_add(hs_junit *rep, const char *scn, const char *name, const char *kind, bool pass,
		  bool error, const char *detail, double secs);
/* The whole report into path; 0 on success. */
int hs_junit_write(const char *path, const hs_junit *rep);

#endif
