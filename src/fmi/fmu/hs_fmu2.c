/* FMI 2.0 Co-Simulation entry points of the motor FMU, over hs_fmu_model
 * (the same model code as FMI 3). FMI 2's Integer is 32 bits: the counts
 * output is the counter wrapped to 32 bits there. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../api/fmi2.h"
#include "hilsim/encoder.h"
#include "hs_fmu_model.h"

typedef struct inst2 {
	hs_fmu_model *m;
	fmi2CallbackLogger log;
	fmi2ComponentEnvironment env;
	char name[128];
	bool logging;
	double t0; /* from fmi2SetupExperiment */
} inst2;

static void log_fmi2(void *user, bool error, const char *msg)
{
	inst2 *x = user;
	if (!x->log || !(error || x->logging))
		return;
	/* the message is FMI 2's format string: '%' doubled, no arguments, so an
	 * importer that prints it as it is shows the same text */
	char fmt[1024];
	size_t n = 0;
	for (const char *p = msg; *p && n + 2 < sizeof fmt; p++) {
		if (*p == '%')
			fmt[n++] = '%';
		fmt[n++] = *p;
	}
	fmt[n] = '\0';
	x->log(x->env, x->name, error ? fmi2Error : fmi2OK, error ? "logStatusError" : "logEvents",
	       fmt);
}

static fmi2Status st(int rc)
{
	return rc ? fmi2Error : fmi2OK;
}

#define M(c) (((inst2 *)(c))->m)

static fmi2Status unsupported(fmi2Component c, const char *fn)
{
	char msg[160];
	snprintf(msg, sizeof msg, "%s: not supported by hilsim's motor FMU", fn);
	log_fmi2(c, true, msg);
	return fmi2Error;
}

const char *fmi2GetTypesPlatform(void)
{
	return "default";
}

const char *fmi2GetVersion(void)
{
	return "2.0";
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String k[])
{
	(void)n, (void)k;
	((inst2 *)c)->logging = on;
	return fmi2OK;
}

/* "file:///a/b" or "file:/a/b" to "/a/b", %XX decoded. */
static int uri_to_path(const char *uri, char *out, size_t cap)
{
	const char *p = uri;
	if (strncmp(p, "file://", 7) == 0)
		p += 7;
	else if (strncmp(p, "file:", 5) == 0)
		p += 5;
	if (p[0] != '/')
		return -1;
	size_t n = 0;
	for (; *p && n + 1 < cap; p++) {
		unsigned v;
		if (p[0] == '%' && sscanf(p + 1, "%2x", &v) == 1) {
			out[n++] = (char)v;
			p += 2;
		} else {
			out[n++] = *p;
		}
	}
	out[n] = '\0';
	return *p ? -1 : 0;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
			      const fmi2CallbackFunctions *fn, fmi2Boolean visible,
			      fmi2Boolean logging)
{
	(void)visible;
	inst2 *x = calloc(1, sizeof *x);
	if (!x)
		return NULL;
	x->log = fn ? fn->logger : NULL;
	x->env = fn ? fn->componentEnvironment : NULL;
	x->logging = logging;
	snprintf(x->name, sizeof x->name, "%s", name ? name : "");
	char dir[4096];
	if (type != fmi2CoSimulation) {
		log_fmi2(x, true, "hilsim's motor FMU is Co-Simulation only");
	} else if (!location || uri_to_path(location, dir, sizeof dir)) {
		log_fmi2(x, true, "fmuResourceLocation is not a file URI");
	} else if ((x->m = hs_fmu_model_new(dir, guid, log_fmi2, x))) {
		return x;
	}
	free(x);
	return NULL;
}

void fmi2FreeInstance(fmi2Component c)
{
	if (!c)
		return;
	hs_fmu_model_free(M(c));
	free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real t0,
			       fmi2Boolean stopDefined, fmi2Real stop)
{
	(void)tolDefined, (void)tol, (void)stopDefined, (void)stop;
	((inst2 *)c)->t0 = t0;
	return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
	return st(hs_fmu_model_enter_init(M(c), ((inst2 *)c)->t0));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
	return st(hs_fmu_model_exit_init(M(c)));
}

fmi2Status fmi2Terminate(fmi2Component c)
{
	return st(hs_fmu_model_terminate(M(c)));
}

fmi2Status fmi2Reset(fmi2Component c)
{
	hs_fmu_model_reset(M(c));
	return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
	return st(hs_fmu_model_get_f64(M(c), vr, n, v));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
	return st(hs_fmu_model_set_f64(M(c), vr, n, v));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
	for (size_t k = 0; k < n; k++) {
		int64_t x;
		if (hs_fmu_model_get_int(M(c), &vr[k], 1, &x))
			return fmi2Error;
		v[k] = (fmi2Integer)hs_encoder_wrap(x, 32); /* identity below 2^31 */
	}
	return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
			  const fmi2Integer v[])
{
	for (size_t k = 0; k < n; k++) {
		int64_t x = v[k];
		if (hs_fmu_model_set_int(M(c), &vr[k], 1, &x))
			return fmi2Error;
	}
	return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
	for (size_t k = 0; k < n; k++) {
		bool x;
		if (hs_fmu_model_get_bool(M(c), &vr[k], 1, &x))
			return fmi2Error;
		v[k] = x ? fmi2True : fmi2False;
	}
	return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
			  const fmi2Boolean v[])
{
	for (size_t k = 0; k < n; k++) {
		bool x = v[k] != fmi2False;
		if (hs_fmu_model_set_bool(M(c), &vr[k], 1, &x))
			return fmi2Error;
	}
	return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
	(void)vr, (void)v;
	return n ? unsupported(c, "fmi2GetString (no String variables)") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
			 const fmi2String v[])
{
	(void)vr, (void)v;
	return n ? unsupported(c, "fmi2SetString (no String variables)") : fmi2OK;
}

/* ---- FMU state (hs_fmu_model's byte image) ---- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
	hs_fmu_state *x = hs_fmu_state_get(M(c), *s);
	if (!x)
		return fmi2Error;
	*s = x;
	return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
	return st(hs_fmu_state_set(M(c), s));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
	(void)c;
	if (s) {
		hs_fmu_state_free(*s);
		*s = NULL;
	}
	return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{
	(void)c;
	*size = hs_fmu_state_size(s);
	return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte out[], size_t size)
{
	return st(hs_fmu_state_serialize(M(c), s, out, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t size,
				   fmi2FMUstate *s)
{
	hs_fmu_state *x = hs_fmu_state_deserialize(M(c), in, size);
	if (!x)
		return fmi2Error;
	*s = x;
	return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
					const fmi2ValueReference k[], size_t nk,
					const fmi2Real dk[], fmi2Real du[])
{
	(void)u, (void)nu, (void)k, (void)nk, (void)dk, (void)du;
	return unsupported(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
				       const fmi2Integer o[], const fmi2Real v[])
{
	(void)vr, (void)n, (void)o, (void)v;
	return unsupported(c, "fmi2SetRealInputDerivatives (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
					const fmi2Integer o[], fmi2Real v[])
{
	(void)vr, (void)n, (void)o, (void)v;
	return unsupported(c, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
	(void)noSetPrior;
	return st(hs_fmu_model_do_step(M(c), t, h));
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
	return unsupported(c, "fmi2CancelStep (doStep is synchronous)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{
	(void)s, (void)v;
	return unsupported(c, "fmi2GetStatus (doStep is synchronous)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
	(void)s, (void)v;
	return unsupported(c, "fmi2GetRealStatus (doStep is synchronous)");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{
	(void)s, (void)v;
	return unsupported(c, "fmi2GetIntegerStatus (doStep is synchronous)");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
	(void)s, (void)v;
	return unsupported(c, "fmi2GetBooleanStatus (doStep is synchronous)");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{
	(void)s, (void)v;
	return unsupported(c, "fmi2GetStringStatus (doStep is synchronous)");
}
