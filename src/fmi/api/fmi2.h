/* The FMI 2.0 C API for Co-Simulation: the platform types and the functions
 * a Co-Simulation FMU exports, written from the FMI 2.0.4 standard
 * (fmi-standard.org, sections 2.1 and 4.2). Declarations only; no file of
 * the standard's distribution is copied. */
#ifndef HS_FMI2_H
#define HS_FMI2_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;

#define fmi2True  1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
	fmi2DoStepStatus,
	fmi2PendingStatus,
	fmi2LastSuccessfulTime,
	fmi2Terminated
} fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment env, fmi2String instanceName,
				   fmi2Status status, fmi2String category, fmi2String message, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t nobj, size_t size);
typedef void (*fmi2CallbackFreeMemory)(void *obj);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment env, fmi2Status status);

typedef struct {
	const fmi2CallbackLogger logger;
	const fmi2CallbackAllocateMemory allocateMemory;
	const fmi2CallbackFreeMemory freeMemory;
	const fmi2StepFinished stepFinished;
	const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define HS_FMI2_FN(ret, name, args)                                                                \
	typedef ret(*name##TYPE) args;                                                             \
	ret name args

HS_FMI2_FN(const char *, fmi2GetTypesPlatform, (void));
HS_FMI2_FN(const char *, fmi2GetVersion, (void));
HS_FMI2_FN(fmi2Status, fmi2SetDebugLogging,
	   (fmi2Component, fmi2Boolean loggingOn, size_t nCategories,
	    const fmi2String categories[]));
HS_FMI2_FN(fmi2Component, fmi2Instantiate,
	   (fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
	    fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
	    fmi2Boolean visible, fmi2Boolean loggingOn));
HS_FMI2_FN(void, fmi2FreeInstance, (fmi2Component));
HS_FMI2_FN(fmi2Status, fmi2SetupExperiment,
	   (fmi2Component, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
	    fmi2Boolean stopTimeDefined, fmi2Real stopTime));
HS_FMI2_FN(fmi2Status, fmi2EnterInitializationMode, (fmi2Component));
HS_FMI2_FN(fmi2Status, fmi2ExitInitializationMode, (fmi2Component));
HS_FMI2_FN(fmi2Status, fmi2Terminate, (fmi2Component));
HS_FMI2_FN(fmi2Status, fmi2Reset, (fmi2Component));

#define HS_FMI2_GETSET(T)                                                                          \
	HS_FMI2_FN(fmi2Status, fmi2Get##T,                                                         \
		   (fmi2Component, const fmi2ValueReference vr[], size_t nvr, fmi2##T value[]));   \
	HS_FMI2_FN(                                                                                \
	    fmi2Status, fmi2Set##T,                                                                \
	    (fmi2Component, const fmi2ValueReference vr[], size_t nvr, const fmi2##T value[]))
HS_FMI2_GETSET(Real);
HS_FMI2_GETSET(Integer);
HS_FMI2_GETSET(Boolean);
HS_FMI2_GETSET(String);

HS_FMI2_FN(fmi2Status, fmi2GetFMUstate, (fmi2Component, fmi2FMUstate *state));
HS_FMI2_FN(fmi2Status, fmi2SetFMUstate, (fmi2Component, fmi2FMUstate state));
HS_FMI2_FN(fmi2Status, fmi2FreeFMUstate, (fmi2Component, fmi2FMUstate *state));
HS_FMI2_FN(fmi2Status, fmi2SerializedFMUstateSize,
	   (fmi2Component, fmi2FMUstate state, size_t *size));
HS_FMI2_FN(fmi2Status, fmi2SerializeFMUstate,
	   (fmi2Component, fmi2FMUstate state, fmi2Byte serializedState[], size_t size));
HS_FMI2_FN(fmi2Status, fmi2DeSerializeFMUstate,
	   (fmi2Component, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *state));
HS_FMI2_FN(fmi2Status, fmi2GetDirectionalDerivative,
	   (fmi2Component, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
	    const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
	    fmi2Real dvUnknown[]));

/* Co-Simulation */
HS_FMI2_FN(fmi2Status, fmi2SetRealInputDerivatives,
	   (fmi2Component, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
	    const fmi2Real value[]));
HS_FMI2_FN(fmi2Status, fmi2GetRealOutputDerivatives,
	   (fmi2Component, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
	    fmi2Real value[]));
HS_FMI2_FN(fmi2Status, fmi2DoStep,
	   (fmi2Component, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
	    fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint));
HS_FMI2_FN(fmi2Status, fmi2CancelStep, (fmi2Component));
HS_FMI2_FN(fmi2Status, fmi2GetStatus, (fmi2Component, const fmi2StatusKind s, fmi2Status *value));
HS_FMI2_FN(fmi2Status, fmi2GetRealStatus, (fmi2Component, const fmi2StatusKind s, fmi2Real *value));
HS_FMI2_FN(fmi2Status, fmi2GetIntegerStatus,
	   (fmi2Component, const fmi2StatusKind s, fmi2Integer *value));
HS_FMI2_FN(fmi2Status, fmi2GetBooleanStatus,
	   (fmi2Component, const fmi2StatusKind s, fmi2Boolean *value));
HS_FMI2_FN(fmi2Status, fmi2GetStringStatus,
	   (fmi2Component, const fmi2StatusKind s, fmi2String *value));

#ifdef __cplusplus
}
#endif
#endif
