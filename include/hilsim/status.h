/* hilsim status codes: one type for every fallible call.
 *
 * HS_OK is 0; each error is a named negative code. Calls that can explain an
 * error take an optional hs_err out-parameter that receives a one-line
 * message such as "re30.ini:4: R_ohm = -1: must be > 0".
 */
#ifndef HILSIM_STATUS_H
#define HILSIM_STATUS_H

/* Marks the public API: the shared libraries export these symbols only
 * (everything else is built with -fvisibility=hidden). */
#ifndef HS_API
#if defined(__GNUC__) || defined(__clang__)
#define HS_API __attribute__((visibility("default")))
#else
#define HS_API
#endif
#endif

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hs_status {
	HS_OK = 0,
	HS_ERR_INVALID = -1,  /* an argument or parameter out of its range */
	HS_ERR_PARSE = -2,    /* a file or string could not be parsed */
	HS_ERR_IO = -3,       /* open/read/write failed */
	HS_ERR_NOMEM = -4,    /* allocation failed (init time only) */
	HS_ERR_UNSTABLE = -5, /* solver and step size give an unstable scheme */
	HS_ERR_PERM = -6,     /* not permitted (real-time set-up) */
	HS_ERR_TIMEOUT = -7,  /* nothing arrived in time */
	HS_ERR_PROTO = -8,    /* malformed or unexpected message */
} hs_status;

/* A human-readable error message. Owned by the caller; zero it or leave it
 * uninitialised: a failing call always writes a terminated message. */
typedef struct hs_err {
	char msg[512];
} hs_err;

/* Short fixed name of a status ("invalid argument"). Any thread. */
HS_API const char *hs_status_str(hs_status s);

/* printf-style helper that fills err (if non-NULL) and returns code. */
HS_API hs_status hs_fail(hs_err *err, hs_status code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#ifdef __cplusplus
}
#endif
#endif
