/* An ECU in a process of its own, started by hilsim (a scenario's
 * reference ECU or [ecu] command): the peer at the far end of an
 * endpoint (hilsim/endpoint.h). Init time and the caller's thread; none
 * of it is RT. */
#ifndef HILSIM_ECU_PROCESS_H
#define HILSIM_ECU_PROCESS_H

#include <stdbool.h>

#include "hilsim/endpoint.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_ecu_process hs_ecu_process; /* opaque */

/* Starts argv[0] with argv (NULL-terminated), or, with argv NULL,
 * /bin/sh -c shell_cmd in folder dir (an author's own command line, run
 * like a make recipe). Errors name what could not start. */
HS_API hs_status hs_ecu_process_start(char *const *argv, const char *shell_cmd, const char *dir,
				      hs_ecu_process **out, hs_err *err);
/* True once it has exited, with *code its exit status (-1: killed by a
 * signal). Does not block. */
HS_API bool hs_ecu_process_exited(hs_ecu_process *p, int *code);
/* Waits up to timeout_s for it to exit (SIGKILL after), then its exit
 * status as hs_ecu_process_exited gives it. */
HS_API int hs_ecu_process_wait(hs_ecu_process *p, double timeout_s);
/* Makes p ep's peer: the endpoint's peer is gone once p exited ("the ECU
 * exited with N"), and closing the endpoint kills a p still running and
 * frees it. */
HS_API void hs_ecu_process_attach(hs_ecu_process *p, hs_endpoint *ep);
/* Kills it if still running, reaps it, frees p. NULL is a no-op. */
HS_API void hs_ecu_process_free(hs_ecu_process *p);

#ifdef __cplusplus
}
#endif
#endif
