/* The table of kinds (hs_registry.h). */
#include <stdio.h>
#include <string.h>

#include "hs_registry.h"

bool hs_registry_add(hs_registry *r, const void *item)
{
	const char *key = r->key(item);
	for (size_t k = 0; k < r->n; k++)
		if (strcmp(r->key(r->item[k]), key) == 0)
			return true;
	if (r->n == HS_REGISTRY_MAX)
		return false;
	r->item[r->n++] = item;
	return true;
}

void hs_registry_keys(const hs_registry *r, char *buf, size_t cap)
{
	size_t used = 0;
	snprintf(buf, cap, "none");
	for (size_t k = 0; k < r->n && used < cap; k++)
		used += (size_t)snprintf(buf + used, cap - used, "%s%s", k ? ", " : "",
					 r->key(r->item[k]));
}
