/* A plugin ECU, loaded with dlopen (see hilsim/plugin_ecu.h). */
#include <dlfcn.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/plugin_ecu.h"

struct hs_plugin_ecu {
	void *dl;
	const hs_ecu_plugin *api;
	void *state;
	unsigned n_axes;
	double period_s;
	uint64_t n_steps, next_cmd, served_cycle;
	bool served_any;
	hs_reply reply;
	bool have_reply;
	uint64_t bad_duties;
	int error;
};

hs_status hs_plugin_ecu_open(const char *path, const hs_info *info, const char *args,
			     double period_s, uint64_t n_steps, hs_plugin_ecu **out, hs_err *err)
{
	*out = NULL;
	void *dl = dlopen(path, RTLD_NOW | RTLD_LOCAL);
	if (!dl)
		return hs_fail(err, HS_ERR_IO, "plugin %s: cannot load: %s", path, dlerror());
	const hs_ecu_plugin *api = dlsym(dl, HS_ECU_PLUGIN_SYMBOL);
	hs_status st = HS_OK;
	if (!api)
		st = hs_fail(err, HS_ERR_INVALID,
			     "plugin %s: no symbol %s (see hilsim/ecu_plugin.h)", path,
			     HS_ECU_PLUGIN_SYMBOL);
	else if (api->abi_version != HS_ECU_PLUGIN_ABI)
		st = hs_fail(
		    err, HS_ERR_INVALID,
		    "plugin %s: built for ECU plugin ABI %u, this hilsim speaks %u: rebuild it "
		    "against this hilsim's headers",
		    path, api->abi_version, HS_ECU_PLUGIN_ABI);
	else if (!api->init || !api->step)
		st = hs_fail(err, HS_ERR_INVALID, "plugin %s: init and step are required", path);
	void *state = NULL;
	if (!st) {
		int rc = api->init(info, args ? args : "", &state);
		if (rc != 0)
			st = hs_fail(err, HS_ERR_INVALID, "plugin %s (%s): init refused with %d",
				     path, api->name ? api->name : "?", rc);
	}
	if (!st &&
	    (st = hs_plugin_ecu_from(api, state, info->n_axes, period_s, n_steps, out, err)) &&
	    api->fini)
		api->fini(state);
	if (st) {
		dlclose(dl);
		return st;
	}
	(*out)->dl = dl;
	return HS_OK;
}

hs_status hs_plugin_ecu_from(const hs_ecu_plugin *api, void *state, unsigned n_axes,
			     double period_s, uint64_t n_steps, hs_plugin_ecu **out, hs_err *err)
{
	*out = NULL;
	if (!api->step || n_axes < 1 || n_axes > HS_PROTO_MAX_AXES)
		return hs_fail(err, HS_ERR_INVALID, "ECU %s: needs a step and 1..%u axes",
			       api->name ? api->name : "?", HS_PROTO_MAX_AXES);
	hs_plugin_ecu *p = calloc(1, sizeof *p);
	if (!p)
		return hs_fail(err, HS_ERR_NOMEM, "plugin: out of memory");
	p->api = api;
	p->state = state;
	p->n_axes = n_axes;
	p->period_s = period_s;
	p->n_steps = n_steps;
	*out = p;
	return HS_OK;
}

void hs_plugin_ecu_close(hs_plugin_ecu *p)
{
	if (!p)
		return;
	if (p->api->fini)
		p->api->fini(p->state);
	if (p->dl)
		dlclose(p->dl);
	free(p);
}

static bool plugin_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	(void)frames_left;
	hs_plugin_ecu *p = ctx;
	if ((p->served_any && cycle == p->served_cycle) || p->next_cmd >= p->n_steps || p->error)
		return false;
	p->served_any = true;
	p->served_cycle = cycle;
	double duty[HS_PROTO_MAX_AXES] = {0};
	double t = (double)p->next_cmd * p->period_s;
	int rc = p->api->step(p->state, p->have_reply ? &p->reply : NULL, t, duty);
	p->have_reply = false;
	if (rc != 0) {
		p->error = rc;
		return false;
	}
	out->seq = (uint32_t)(p->next_cmd + 1);
	out->n_axes = p->n_axes;
	out->t_ns = 0;
	for (unsigned a = 0; a < p->n_axes; a++) {
		float f = (float)duty[a]; /* the wire carries f32 */
		if (!isfinite(f)) {
			p->bad_duties++;
			f = 0.0f;
		}
		out->duty[a] = f;
	}
	p->next_cmd++;
	return true;
}

static bool plugin_send(void *ctx, const hs_reply *r)
{
	hs_plugin_ecu *p = ctx;
	p->reply = *r;
	p->have_reply = true;
	return true;
}

static bool plugin_send_frame(void *ctx, const uint8_t *frame, size_t len)
{
	hs_plugin_ecu *p = ctx;
	hs_reply r;
	if (hs_proto_decode_reply(frame, len, &r) == HS_REJ_NONE) {
		p->reply = r;
		p->have_reply = true;
	}
	return true;
}

hs_cmd_source hs_plugin_ecu_source(hs_plugin_ecu *p)
{
	return (hs_cmd_source){.next = plugin_next, .ctx = p};
}

hs_reply_sink hs_plugin_ecu_sink(hs_plugin_ecu *p)
{
	return (hs_reply_sink){.send = plugin_send, .send_frame = plugin_send_frame, .ctx = p};
}

uint64_t hs_plugin_ecu_bad_duties(const hs_plugin_ecu *p)
{
	return p->bad_duties;
}

int hs_plugin_ecu_error(const hs_plugin_ecu *p)
{
	return p->error;
}
