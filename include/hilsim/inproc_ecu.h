/* An in-process ECU: code with the plugin ABI (hilsim/ecu_plugin.h),
 * loaded from a shared object or already in this program (the reference
 * law, hilsim/refecu.h; Python's duties), as an endpoint
 * (hilsim/endpoint.h) for the HIL session's offline or lockstep driver:
 * one command per cycle, the reply to it before the next. Init time:
 * hs_inproc_ecu_open loads the shared object with dlopen, checks its ABI
 * version and calls its init. (hilsim/ecu_plugin.h is what a plugin
 * implements; this header is the host's side.) */
#ifndef HILSIM_INPROC_ECU_H
#define HILSIM_INPROC_ECU_H

#include "hilsim/ecu_plugin.h"
#include "hilsim/hil.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_inproc_ecu hs_inproc_ecu; /* opaque */

/* Loads path; errors name the file and what is wrong (cannot load, no
 * HS_ECU_PLUGIN_SYMBOL, another ABI version, init refused). info and args
 * are handed to the plugin's init. period_s and n_steps: the commands it
 * will be asked for (t = k * period_s, k = 0 .. n_steps - 1). */
HS_API hs_status hs_inproc_ecu_open(const char *path, const hs_info *info, const char *args,
				    double period_s, uint64_t n_steps, hs_inproc_ecu **out,
				    hs_err *err);
/* An ECU already in this program, with the same ABI: api's step and fini
 * run on state (ready, owned by the caller; init is not called; fini, if
 * set, is at close). The sequencing, the f32 duties and the count of bad
 * ones are the same as for a loaded plugin. */
HS_API hs_status hs_inproc_ecu_from(const hs_ecu_plugin *api, void *state, unsigned n_axes,
				    double period_s, uint64_t n_steps, hs_inproc_ecu **out,
				    hs_err *err);
HS_API void hs_inproc_ecu_close(hs_inproc_ecu *p);
/* The ECU as an endpoint for hs_hil_new: p is borrowed (close the
 * session, then p). No session ops; its peer is gone once a step returned
 * an error. Init time. */
HS_API hs_status hs_inproc_ecu_endpoint(hs_inproc_ecu *p, hs_endpoint **out, hs_err *err);
/* Duties that were not finite (replaced by 0); a step that returned an
 * error (the run then stops), with its code. */
HS_API uint64_t hs_inproc_ecu_bad_duties(const hs_inproc_ecu *p);
HS_API int hs_inproc_ecu_error(const hs_inproc_ecu *p);

#ifdef __cplusplus
}
#endif
#endif
