/* A thin layer over libinih that adds what its handler lacks: the line
 * number of every key, and one error message that names file and line. */
#ifndef HS_INI_H
#define HS_INI_H

#include <stdbool.h>

#include "../util/hs_parse.h"
#include "hilsim/status.h"

/* The longest line accepted: libinih reads lines in chunks of its
 * INI_MAX_LINE (200 bytes with the NUL); a longer line is refused, named. */
#define HS_INI_MAX_LINE 199

/* Called for each key, with the line of the key and of its [section]
 * header (0 before any header). Return HS_OK, or fill err (without the
 * "file:line: " prefix, which is added from *line; set *line to
 * section_line to blame the header) and return an error to stop. It is
 * also called once per section header with key and value NULL, so a
 * section with no keys is seen too. */
typedef hs_status (*hs_ini_handler)(void *user, const char *section, const char *key,
				    const char *value, int *line, int section_line, hs_err *err);

/* Parses text (named `name` in messages). On error, err->msg is
 * "name:line: message". */
hs_status hs_ini_parse_string(const char *text, const char *name, hs_ini_handler h, void *user,
			      hs_err *err);
hs_status hs_ini_parse_file(const char *path, hs_ini_handler h, void *user, hs_err *err);

/* Every key of a file with its line, for readers that look keys up by
 * name and then check that none was left unread (scenarios, CAN maps). */
typedef struct hs_ini_kv {
	char section[64], key[48], value[HS_INI_MAX_LINE + 1];
	int line, section_line;
	bool used;
} hs_ini_kv;

typedef struct hs_ini_table {
	hs_ini_kv *kv;
	int n, cap;
} hs_ini_table;

/* The hs_ini_handler that fills a table (user: the table, zeroed at
 * first). A key or a section given twice is refused with the first line; a
 * section header is kept as a key-less entry (used), so an empty section
 * is seen too. */
hs_status hs_ini_table_add(void *user, const char *section, const char *key, const char *value,
			   int *line, int section_line, hs_err *err);
/* The entry, marked used; NULL if absent. */
hs_ini_kv *hs_ini_table_find(hs_ini_table *t, const char *section, const char *key);
/* The header line of a section (0: no such section). */
int hs_ini_table_section_line(const hs_ini_table *t, const char *section);
void hs_ini_table_free(hs_ini_table *t);

#endif
