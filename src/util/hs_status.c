/* Status names and the error-message helper. */
#include <stdarg.h>
#include <stdio.h>

#include "hilsim/status.h"

const char *hs_status_str(hs_status s)
{
	switch (s) {
	case HS_OK: return "ok";
	case HS_ERR_INVALID: return "invalid argument";
	case HS_ERR_PARSE: return "parse error";
	case HS_ERR_IO: return "i/o error";
	case HS_ERR_NOMEM: return "out of memory";
	case HS_ERR_UNSTABLE: return "unstable configuration";
	case HS_ERR_PERM: return "not permitted";
	case HS_ERR_TIMEOUT: return "timeout";
	case HS_ERR_PROTO: return "protocol error";
	}
	return "unknown status";
}

hs_status hs_fail(hs_err *err, hs_status code, const char *fmt, ...)
{
	if (err) {
		va_list ap;
		va_start(ap, fmt);
		vsnprintf(err->msg, sizeof err->msg, fmt, ap);
		va_end(ap);
	}
	return code;
}
