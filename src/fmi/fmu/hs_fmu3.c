/* FMI 3.0 Co-Simulation entry points of the motor FMU, over hs_fmu_model.
 * Model Exchange and Scheduled Execution are not offered: their
 * instantiation returns NULL with a logged message, as the standard asks
 * of an FMU that does not provide an interface type. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../api/fmi3.h"
#include "hs_fmu_model.h"

typedef struct inst3 {
	hs_fmu_model *m;
	fmi3LogMessageCallback log;
	fmi3InstanceEnvironment env;
	bool logging;
} inst3;

static void log_fmi3(void *user, bool error, const char *msg)
{
	inst3 *x = user;
	if (x->log && (error || x->logging))
		x->log(x->env, error ? fmi3Error : fmi3OK, error ? "logStatusError" : "logEvents",
		       msg);
}

static fmi3Status st(int rc)
{
	return rc ? fmi3Error : fmi3OK;
}

#define M(i) (((inst3 *)(i))->m)

static fmi3Status unsupported(fmi3Instance i, const char *fn)
{
	char msg[160];
	snprintf(msg, sizeof msg, "%s: not supported by hilsim's motor FMU (Co-Simulation only)",
		 fn);
	log_fmi3(i, true, msg);
	return fmi3Error;
}

const char *fmi3GetVersion(void)
{
	return "3.0";
}

fmi3Status fmi3SetDebugLogging(fmi3Instance i, fmi3Boolean on, size_t n, const fmi3String c[])
{
	(void)n, (void)c;
	((inst3 *)i)->logging = on;
	return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res,
					  fmi3Boolean visible, fmi3Boolean logging,
					  fmi3InstanceEnvironment env, fmi3LogMessageCallback log)
{
	(void)token, (void)res, (void)visible, (void)logging;
	if (log)
		log(env, fmi3Error, "logStatusError",
		    "hilsim's motor FMU is Co-Simulation only; Model Exchange is not provided");
	(void)name;
	return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res,
					 fmi3Boolean visible, fmi3Boolean logging,
					 fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
					 const fmi3ValueReference req[], size_t nreq,
					 fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
					 fmi3IntermediateUpdateCallback update)
{
	(void)name, (void)visible, (void)earlyReturnAllowed, (void)req, (void)nreq, (void)update;
	inst3 *x = calloc(1, sizeof *x);
	if (!x)
		return NULL;
	x->log = log;
	x->env = env;
	x->logging = logging;
	if (eventModeUsed) {
		log_fmi3(x, true, "eventModeUsed: the motor FMU has no event mode");
		free(x);
		return NULL;
	}
	if (!res) {
		log_fmi3(x, true, "instantiate: no resource path (the start values live there)");
		free(x);
		return NULL;
	}
	x->m = hs_fmu_model_new(res, token, log_fmi3, x);
	if (!x->m) {
		free(x);
		return NULL;
	}
	return x;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String name, fmi3String token, fmi3String res, fmi3Boolean visible, fmi3Boolean logging,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback log, fmi3ClockUpdateCallback clock,
    fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock)
{
	(void)name, (void)token, (void)res, (void)visible, (void)logging, (void)clock, (void)lock,
	    (void)unlock;
	if (log)
		log(env, fmi3Error, "logStatusError",
		    "hilsim's motor FMU is Co-Simulation only; Scheduled Execution is not "
		    "provided");
	return NULL;
}

void fmi3FreeInstance(fmi3Instance i)
{
	if (!i)
		return;
	hs_fmu_model_free(M(i));
	free(i);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean tolDefined, fmi3Float64 tol,
				       fmi3Float64 t0, fmi3Boolean stopDefined, fmi3Float64 stop)
{
	(void)tolDefined, (void)tol, (void)stopDefined, (void)stop;
	return st(hs_fmu_model_enter_init(M(i), t0));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance i)
{
	return st(hs_fmu_model_exit_init(M(i)));
}

fmi3Status fmi3EnterEventMode(fmi3Instance i)
{
	return unsupported(i, "fmi3EnterEventMode");
}

fmi3Status fmi3Terminate(fmi3Instance i)
{
	return st(hs_fmu_model_terminate(M(i)));
}

fmi3Status fmi3Reset(fmi3Instance i)
{
	hs_fmu_model_reset(M(i));
	return fmi3OK;
}

/* The value types this FMU has: Float64, Int32, Int64, Boolean. */
fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
			  fmi3Float64 v[], size_t nv)
{
	if (nv != nvr)
		return unsupported(i, "fmi3GetFloat64 of arrays");
	return st(hs_fmu_model_get_f64(M(i), vr, nvr, v));
}

fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
			  const fmi3Float64 v[], size_t nv)
{
	if (nv != nvr)
		return unsupported(i, "fmi3SetFloat64 of arrays");
	return st(hs_fmu_model_set_f64(M(i), vr, nvr, v));
}

#define INT_GETSET(T, C)                                                                           \
	fmi3Status fmi3Get##T(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,           \
			      fmi3##T v[], size_t nv)                                              \
	{                                                                                          \
		if (nv != nvr)                                                                     \
			return unsupported(i, "fmi3Get" #T " of arrays");                          \
		for (size_t k = 0; k < nvr; k++) {                                                 \
			int64_t x;                                                                 \
			if (hs_fmu_model_get_int(M(i), &vr[k], 1, &x))                             \
				return fmi3Error;                                                  \
			v[k] = (C)x;                                                               \
		}                                                                                  \
		return fmi3OK;                                                                     \
	}                                                                                          \
	fmi3Status fmi3Set##T(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,           \
			      const fmi3##T v[], size_t nv)                                        \
	{                                                                                          \
		if (nv != nvr)                                                                     \
			return unsupported(i, "fmi3Set" #T " of arrays");                          \
		for (size_t k = 0; k < nvr; k++) {                                                 \
			int64_t x = (int64_t)v[k];                                                 \
			if (hs_fmu_model_set_int(M(i), &vr[k], 1, &x))                             \
				return fmi3Error;                                                  \
		}                                                                                  \
		return fmi3OK;                                                                     \
	}
INT_GETSET(Int32, int32_t)
INT_GETSET(Int64, int64_t)

fmi3Status fmi3GetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
			  fmi3Boolean v[], size_t nv)
{
	if (nv != nvr)
		return unsupported(i, "fmi3GetBoolean of arrays");
	return st(hs_fmu_model_get_bool(M(i), vr, nvr, v));
}

fmi3Status fmi3SetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
			  const fmi3Boolean v[], size_t nv)
{
	if (nv != nvr)
		return unsupported(i, "fmi3SetBoolean of arrays");
	return st(hs_fmu_model_set_bool(M(i), vr, nvr, v));
}

/* Types the FMU has no variable of: any call names a wrong reference. */
#define NO_TYPE(T)                                                                                 \
	fmi3Status fmi3Get##T(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,           \
			      fmi3##T v[], size_t nv)                                              \
	{                                                                                          \
		(void)vr, (void)v, (void)nv;                                                       \
		return nvr ? unsupported(i, "fmi3Get" #T " (no variable has this type)") : fmi3OK; \
	}                                                                                          \
	fmi3Status fmi3Set##T(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,           \
			      const fmi3##T v[], size_t nv)                                        \
	{                                                                                          \
		(void)vr, (void)v, (void)nv;                                                       \
		return nvr ? unsupported(i, "fmi3Set" #T " (no variable has this type)") : fmi3OK; \
	}
NO_TYPE(Float32)
NO_TYPE(Int8)
NO_TYPE(UInt8)
NO_TYPE(Int16)
NO_TYPE(UInt16)
NO_TYPE(UInt32)
NO_TYPE(UInt64)
NO_TYPE(String)

fmi3Status fmi3GetBinary(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
			 fmi3Binary v[], size_t nv)
{
	(void)vr, (void)sizes, (void)v, (void)nv;
	return nvr ? unsupported(i, "fmi3GetBinary (no variable has this type)") : fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
			 const size_t sizes[], const fmi3Binary v[], size_t nv)
{
	(void)vr, (void)sizes, (void)v, (void)nv;
	return nvr ? unsupported(i, "fmi3SetBinary (no variable has this type)") : fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3Clock v[])
{
	(void)vr, (void)v;
	return nvr ? unsupported(i, "fmi3GetClock (no clocks)") : fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
			const fmi3Clock v[])
{
	(void)vr, (void)v;
	return nvr ? unsupported(i, "fmi3SetClock (no clocks)") : fmi3OK;
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance i, fmi3ValueReference vr, size_t *n)
{
	(void)vr, (void)n;
	return unsupported(i, "fmi3GetNumberOfVariableDependencies (see the ModelStructure)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance i, fmi3ValueReference dep, size_t e1[],
				       fmi3ValueReference ind[], size_t e2[],
				       fmi3DependencyKind kinds[], size_t n)
{
	(void)dep, (void)e1, (void)ind, (void)e2, (void)kinds, (void)n;
	return unsupported(i, "fmi3GetVariableDependencies (see the ModelStructure)");
}

/* ---- FMU state (hs_fmu_model's byte image) ---- */

fmi3Status fmi3GetFMUState(fmi3Instance i, fmi3FMUState *s)
{
	hs_fmu_state *x = hs_fmu_state_get(M(i), *s);
	if (!x)
		return fmi3Error;
	*s = x;
	return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance i, fmi3FMUState s)
{
	return st(hs_fmu_state_set(M(i), s));
}

fmi3Status fmi3FreeFMUState(fmi3Instance i, fmi3FMUState *s)
{
	(void)i;
	if (s) {
		hs_fmu_state_free(*s);
		*s = NULL;
	}
	return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance i, fmi3FMUState s, size_t *size)
{
	(void)i;
	*size = hs_fmu_state_size(s);
	return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance i, fmi3FMUState s, fmi3Byte out[], size_t size)
{
	return st(hs_fmu_state_serialize(M(i), s, out, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance i, const fmi3Byte in[], size_t size,
				   fmi3FMUState *s)
{
	hs_fmu_state *x = hs_fmu_state_deserialize(M(i), in, size);
	if (!x)
		return fmi3Error;
	*s = x;
	return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance i, const fmi3ValueReference u[], size_t nu,
					const fmi3ValueReference k[], size_t nk,
					const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[],
					size_t nsens)
{
	(void)u, (void)nu, (void)k, (void)nk, (void)seed, (void)ns, (void)sens, (void)nsens;
	return unsupported(i, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance i, const fmi3ValueReference u[], size_t nu,
				    const fmi3ValueReference k[], size_t nk,
				    const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[],
				    size_t nsens)
{
	(void)u, (void)nu, (void)k, (void)nk, (void)seed, (void)ns, (void)sens, (void)nsens;
	return unsupported(i, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance i)
{
	return unsupported(i, "fmi3EnterConfigurationMode");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance i)
{
	return unsupported(i, "fmi3ExitConfigurationMode");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
				  fmi3Float64 iv[], fmi3IntervalQualifier q[])
{
	(void)vr, (void)n, (void)iv, (void)q;
	return unsupported(i, "fmi3GetIntervalDecimal (no clocks)");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
				   fmi3UInt64 c[], fmi3UInt64 r[], fmi3IntervalQualifier q[])
{
	(void)vr, (void)n, (void)c, (void)r, (void)q;
	return unsupported(i, "fmi3GetIntervalFraction (no clocks)");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
			       fmi3Float64 s[])
{
	(void)vr, (void)n, (void)s;
	return unsupported(i, "fmi3GetShiftDecimal (no clocks)");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
				fmi3UInt64 c[], fmi3UInt64 r[])
{
	(void)vr, (void)n, (void)c, (void)r;
	return unsupported(i, "fmi3GetShiftFraction (no clocks)");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
				  const fmi3Float64 iv[])
{
	(void)vr, (void)n, (void)iv;
	return unsupported(i, "fmi3SetIntervalDecimal (no clocks)");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
				   const fmi3UInt64 c[], const fmi3UInt64 r[])
{
	(void)vr, (void)n, (void)c, (void)r;
	return unsupported(i, "fmi3SetIntervalFraction (no clocks)");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
			       const fmi3Float64 s[])
{
	(void)vr, (void)n, (void)s;
	return unsupported(i, "fmi3SetShiftDecimal (no clocks)");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
				const fmi3UInt64 c[], const fmi3UInt64 r[])
{
	(void)vr, (void)n, (void)c, (void)r;
	return unsupported(i, "fmi3SetShiftFraction (no clocks)");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance i)
{
	return unsupported(i, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance i, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c,
				    fmi3Boolean *d, fmi3Boolean *e, fmi3Float64 *f)
{
	(void)a, (void)b, (void)c, (void)d, (void)e, (void)f;
	return unsupported(i, "fmi3UpdateDiscreteStates (no event mode)");
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance i)
{
	return unsupported(i, "fmi3EnterContinuousTimeMode (Model Exchange)");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance i, fmi3Boolean a, fmi3Boolean *b,
				       fmi3Boolean *c)
{
	(void)a, (void)b, (void)c;
	return unsupported(i, "fmi3CompletedIntegratorStep (Model Exchange)");
}

fmi3Status fmi3SetTime(fmi3Instance i, fmi3Float64 t)
{
	(void)t;
	return unsupported(i, "fmi3SetTime (Model Exchange)");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance i, const fmi3Float64 x[], size_t n)
{
	(void)x, (void)n;
	return unsupported(i, "fmi3SetContinuousStates (Model Exchange)");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance i, fmi3Float64 x[], size_t n)
{
	(void)x, (void)n;
	return unsupported(i, "fmi3GetContinuousStateDerivatives (Model Exchange)");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance i, fmi3Float64 x[], size_t n)
{
	(void)x, (void)n;
	return unsupported(i, "fmi3GetEventIndicators (Model Exchange)");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance i, fmi3Float64 x[], size_t n)
{
	(void)x, (void)n;
	return unsupported(i, "fmi3GetContinuousStates (Model Exchange)");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance i, fmi3Float64 x[], size_t n)
{
	(void)x, (void)n;
	return unsupported(i, "fmi3GetNominalsOfContinuousStates (Model Exchange)");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance i, size_t *n)
{
	(void)i;
	*n = 0;
	return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance i, size_t *n)
{
	(void)i;
	*n = 0;
	return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance i)
{
	return unsupported(i, "fmi3EnterStepMode (no event mode: the instance is in step mode "
			      "after initialization)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
				    const fmi3Int32 o[], fmi3Float64 v[], size_t nv)
{
	(void)vr, (void)n, (void)o, (void)v, (void)nv;
	return unsupported(i, "fmi3GetOutputDerivatives (maxOutputDerivativeOrder is 0)");
}

fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
		      fmi3Boolean *eventNeeded, fmi3Boolean *terminate, fmi3Boolean *early,
		      fmi3Float64 *lastTime)
{
	(void)noSetPrior;
	int rc = hs_fmu_model_do_step(M(i), t, h);
	if (eventNeeded)
		*eventNeeded = false;
	if (terminate)
		*terminate = false;
	if (early)
		*early = false;
	if (lastTime)
		*lastTime = rc ? t : t + h;
	return st(rc);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance i, fmi3ValueReference c, fmi3Float64 t)
{
	(void)c, (void)t;
	return unsupported(i, "fmi3ActivateModelPartition (Scheduled Execution)");
}
