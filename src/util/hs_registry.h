/* A table of kinds the parts register: endpoint kinds by prefix, plant
 * files by suffix, emulated targets by name. Each kind is a const struct
 * of the part's; the table keeps a pointer, one per key (registering a key
 * again keeps the first). Init time: parts register before any run, from
 * one thread. */
#ifndef HS_REGISTRY_H
#define HS_REGISTRY_H

#include <stdbool.h>
#include <stddef.h>

#define HS_REGISTRY_MAX 12

typedef struct hs_registry {
	const void *item[HS_REGISTRY_MAX];
	size_t n;
	const char *(*key)(const void *item); /* the name a kind is registered by */
} hs_registry;

/* Adds item unless its key is there. False when the table is full. */
bool hs_registry_add(hs_registry *r, const void *item);
/* The keys, "a, b, c", into buf ("none" for an empty table). */
void hs_registry_keys(const hs_registry *r, char *buf, size_t cap);

#endif
