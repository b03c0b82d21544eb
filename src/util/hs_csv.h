/* Numeric CSV tables with a header row, read with libcsv.
 *
 * Every cell must be a finite number; blank lines and lines starting with
 * '#' are skipped. Errors name the file, the line and the column. Init time
 * only (allocates).
 */
#ifndef HS_CSV_H
#define HS_CSV_H

#include <stddef.h>

#include "hilsim/status.h"

typedef struct hs_csv {
	size_t ncols;
	size_t nrows;
	char **names; /* ncols header names */
	double *v;    /* nrows x ncols, row-major */
	int *line;    /* source line of each row */
} hs_csv;

hs_status hs_csv_read(const char *path, hs_csv *out, hs_err *err);
void hs_csv_free(hs_csv *t);

/* Index of the column called name, or -1. */
int hs_csv_col(const hs_csv *t, const char *name);

static inline double hs_csv_at(const hs_csv *t, size_t row, size_t col)
{
	return t->v[row * t->ncols + col];
}

#endif
