/* The table of plant-file kinds the parts register. */
#include <stdio.h>
#include <string.h>

#include "hilsim/plant_file.h"
#include "hs_parse.h"

#define HS_PLANT_FILE_KINDS 8

static const hs_plant_file_kind *kinds[HS_PLANT_FILE_KINDS];
static unsigned n_kinds;

hs_status hs_plant_file_register(const hs_plant_file_kind *kind)
{
	for (unsigned k = 0; k < n_kinds; k++)
		if (strcmp(kinds[k]->suffix, kind->suffix) == 0)
			return HS_OK;
	if (n_kinds == HS_PLANT_FILE_KINDS)
		return HS_ERR_INVALID;
	kinds[n_kinds++] = kind;
	return HS_OK;
}

const hs_plant_file_kind *hs_plant_file_find(const char *path, hs_err *err)
{
	for (unsigned k = 0; k < n_kinds; k++)
		if (hs_ends_with(path, kinds[k]->suffix))
			return kinds[k];
	char known[128] = "none";
	size_t used = 0;
	for (unsigned k = 0; k < n_kinds && used < sizeof known; k++)
		used += (size_t)snprintf(known + used, sizeof known - used, "%s%s (%s)",
					 k ? ", " : "", kinds[k]->suffix, kinds[k]->what);
	hs_fail(err, HS_ERR_INVALID,
		"%s: no plant kind reads this file; known here: %s. An FMU needs the FMI part "
		"(libhilsim-fmi, registered by hs_fmi_register())",
		path, known);
	return NULL;
}
