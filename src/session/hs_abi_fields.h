/* The table scripts/abi_fields.py generates (build/generated/hs_abi_fields.c). */
#ifndef HS_ABI_FIELDS_H
#define HS_ABI_FIELDS_H

#include <stddef.h>

typedef struct hs_abi_field {
	const char *strct, *field;
	size_t offset, size;
} hs_abi_field;

extern const hs_abi_field hs_abi_fields[];
extern const size_t hs_abi_n_fields;

#endif
