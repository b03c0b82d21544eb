/* The table of emulated targets the parts register (hilsim/target.h). */
#include <string.h>

#include "../util/hs_registry.h"
#include "hilsim/target.h"

static const char *name(const void *kind)
{
	return ((const hs_target_kind *)kind)->name;
}

static hs_registry kinds = {.key = name};

hs_status hs_target_register(const hs_target_kind *kind)
{
	return hs_registry_add(&kinds, kind) ? HS_OK : HS_ERR_INVALID;
}

const hs_target_kind *hs_target_find(const char *want, hs_err *err)
{
	for (size_t k = 0; k < kinds.n; k++)
		if (strcmp(name(kinds.item[k]), want) == 0)
			return kinds.item[k];
	char known[128];
	hs_registry_keys(&kinds, known, sizeof known);
	hs_fail(err, HS_ERR_INVALID,
		"no emulated target '%s' here (known: %s); PIL needs its part, libhilsim-pil, "
		"registered by hs_pil_register()",
		want, known);
	return NULL;
}
