/* The table of plant-file kinds the parts register. */
#include <stdio.h>
#include <string.h>

#include "hilsim/plant_file.h"
#include "hs_parse.h"
#include "hs_registry.h"

static const char *suffix(const void *kind)
{
	return ((const hs_plant_file_kind *)kind)->suffix;
}

static hs_registry kinds = {.key = suffix};

hs_status hs_plant_file_register(const hs_plant_file_kind *kind)
{
	return hs_registry_add(&kinds, kind) ? HS_OK : HS_ERR_INVALID;
}

const hs_plant_file_kind *hs_plant_file_find(const char *path, hs_err *err)
{
	for (size_t k = 0; k < kinds.n; k++) {
		const hs_plant_file_kind *pk = kinds.item[k];
		if (hs_ends_with(path, pk->suffix))
			return pk;
	}
	char known[128] = "none";
	size_t used = 0;
	for (size_t k = 0; k < kinds.n && used < sizeof known; k++) {
		const hs_plant_file_kind *pk = kinds.item[k];
		used += (size_t)snprintf(known + used, sizeof known - used, "%s%s (%s)",
					 k ? ", " : "", pk->suffix, pk->what);
	}
	hs_fail(err, HS_ERR_INVALID,
		"%s: no plant kind reads this file; known here: %s. An FMU needs the FMI part "
		"(libhilsim-fmi, registered by hs_fmi_register())",
		path, known);
	return NULL;
}
