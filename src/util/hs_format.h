/* Number formatting for traces and config files. */
#ifndef HS_FORMAT_H
#define HS_FORMAT_H

#include <stddef.h>
#include <stdio.h>

/* Shortest decimal form of v that reads back to exactly v ("0.1", not
 * "0.10000000000000001"); "nan"/"inf" for non-finite values. Returns buf.
 * Any thread; not RT (snprintf). */
char *hs_format_double(char *buf, size_t len, double v);

/* Writes s to f with XML's special characters (< > & ") escaped, for text
 * and attribute values (JUnit reports, an FMU's modelDescription). */
void hs_xml_text(FILE *f, const char *s);

/* Writes s as a JSON string, quotes included, with '"', '\\' and control
 * characters escaped (campaign results, the web view). */
void hs_json_str(FILE *f, const char *s);

#endif
