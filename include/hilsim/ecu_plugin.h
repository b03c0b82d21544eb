/* The ECU plugin ABI: ECU code of your own, built as a shared object and
 * run in process by a scenario ([ecu] kind = plugin, plugin = ./my_ecu.so),
 * stepped with the plant in one loop, no sockets.
 *
 * A plugin exports one constant object named HS_ECU_PLUGIN_SYMBOL:
 *
 *   #include <hilsim/ecu_plugin.h>
 *   static int my_init(const hs_info *info, const char *args, void **state) { ... }
 *   static int my_step(void *state, const hs_reply *r, double t_s, double *duty) { ... }
 *   static void my_fini(void *state) { ... }
 *   HS_PLUGIN_EXPORT const hs_ecu_plugin hs_ecu_plugin_v1 = {
 *       HS_ECU_PLUGIN_ABI, "my-ecu", my_init, my_step, my_fini};
 *
 * The sequence is hilsim-ecu's lockstep one: the first command comes before
 * any reply (step with r = NULL at t = 0 gives it), then each step gets
 * the reply to the previous command (NULL if it was lost on the way, as a
 * reply_drop fault does) and gives the next. A duty that is not finite is
 * counted and replaced by 0. Every call is on the session's thread.
 */
#ifndef HILSIM_ECU_PLUGIN_H
#define HILSIM_ECU_PLUGIN_H

#include <stdint.h>

#include "hilsim/proto.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS_ECU_PLUGIN_ABI    1
#define HS_ECU_PLUGIN_SYMBOL "hs_ecu_plugin_v1"
#if defined(__GNUC__) || defined(__clang__)
#define HS_PLUGIN_EXPORT __attribute__((visibility("default")))
#else
#define HS_PLUGIN_EXPORT
#endif

typedef struct hs_ecu_plugin {
	uint32_t abi_version; /* HS_ECU_PLUGIN_ABI: a plugin built for another is refused */
	const char *name;
	/* Once, before the run: the session's INFO and the scenario's [ecu]
	 * args. *state is the plugin's own. 0 on success; anything else
	 * refuses the run. */
	int (*init)(const hs_info *info, const char *args, void **state);
	/* One command: r is the reply to the previous command, or NULL (the
	 * first, or lost). Writes duty[0..info->n_axes). 0 to go on; anything
	 * else ends the run as an ECU error. */
	int (*step)(void *state, const hs_reply *r, double t_s, double *duty);
	/* Once, after the run. May be NULL. */
	void (*fini)(void *state);
} hs_ecu_plugin;

#ifdef __cplusplus
}
#endif
#endif
