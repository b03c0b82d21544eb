/* The FMI 3.0 C API: the platform types and the functions an FMU exports,
 * written from the FMI 3.0 standard (fmi-standard.org, section 2.2). This is
 * the subset of declarations hilsim's exporter and importer use: every
 * function's prototype, the status and dependency enums, the callbacks.
 * Declarations only; no file of the standard's distribution is copied. */
#ifndef HS_FMI3_H
#define HS_FMI3_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef void *fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef float fmi3Float32;
typedef double fmi3Float64;
typedef int8_t fmi3Int8;
typedef uint8_t fmi3UInt8;
typedef int16_t fmi3Int16;
typedef uint16_t fmi3UInt16;
typedef int32_t fmi3Int32;
typedef uint32_t fmi3UInt32;
typedef int64_t fmi3Int64;
typedef uint64_t fmi3UInt64;
typedef bool fmi3Boolean;
typedef char fmi3Char;
typedef const fmi3Char *fmi3String;
typedef uint8_t fmi3Byte;
typedef const fmi3Byte *fmi3Binary;
typedef bool fmi3Clock;

typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;

typedef enum {
	fmi3Independent,
	fmi3Constant,
	fmi3Fixed,
	fmi3Tunable,
	fmi3Discrete,
	fmi3Dependent
} fmi3DependencyKind;

typedef enum {
	fmi3IntervalNotYetKnown,
	fmi3IntervalUnchanged,
	fmi3IntervalChanged
} fmi3IntervalQualifier;

typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment env, fmi3Status status,
				       fmi3String category, fmi3String message);
typedef void (*fmi3IntermediateUpdateCallback)(
    fmi3InstanceEnvironment env, fmi3Float64 intermediateUpdateTime,
    fmi3Boolean intermediateVariableSetRequested, fmi3Boolean intermediateVariableGetAllowed,
    fmi3Boolean intermediateStepFinished, fmi3Boolean canReturnEarly,
    fmi3Boolean *earlyReturnRequested, fmi3Float64 *earlyReturnTime);
typedef void (*fmi3ClockUpdateCallback)(fmi3InstanceEnvironment env);
typedef void (*fmi3LockPreemptionCallback)(void);
typedef void (*fmi3UnlockPreemptionCallback)(void);

/* Declares NAME as the type NAME##TYPE (for an importer's dlsym table) and
 * as a function (for an exporter). */
#define HS_FMI3_FN(ret, name, args)                                                                \
	typedef ret(*name##TYPE) args;                                                             \
	ret name args

HS_FMI3_FN(const char *, fmi3GetVersion, (void));
HS_FMI3_FN(fmi3Status, fmi3SetDebugLogging,
	   (fmi3Instance, fmi3Boolean loggingOn, size_t nCategories,
	    const fmi3String categories[]));
HS_FMI3_FN(fmi3Instance, fmi3InstantiateModelExchange,
	   (fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
	    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
	    fmi3LogMessageCallback logMessage));
HS_FMI3_FN(fmi3Instance, fmi3InstantiateCoSimulation,
	   (fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
	    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
	    fmi3Boolean earlyReturnAllowed,
	    const fmi3ValueReference requiredIntermediateVariables[],
	    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment env,
	    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate));
HS_FMI3_FN(fmi3Instance, fmi3InstantiateScheduledExecution,
	   (fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
	    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
	    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
	    fmi3LockPreemptionCallback lockPreemption,
	    fmi3UnlockPreemptionCallback unlockPreemption));
HS_FMI3_FN(void, fmi3FreeInstance, (fmi3Instance));
HS_FMI3_FN(fmi3Status, fmi3EnterInitializationMode,
	   (fmi3Instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
	    fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime));
HS_FMI3_FN(fmi3Status, fmi3ExitInitializationMode, (fmi3Instance));
HS_FMI3_FN(fmi3Status, fmi3EnterEventMode, (fmi3Instance));
HS_FMI3_FN(fmi3Status, fmi3Terminate, (fmi3Instance));
HS_FMI3_FN(fmi3Status, fmi3Reset, (fmi3Instance));

#define HS_FMI3_GETSET(T)                                                                          \
	HS_FMI3_FN(fmi3Status, fmi3Get##T,                                                         \
		   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, fmi3##T values[],     \
		    size_t nValues));                                                              \
	HS_FMI3_FN(fmi3Status, fmi3Set##T,                                                         \
		   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr,                       \
		    const fmi3##T values[], size_t nValues))
HS_FMI3_GETSET(Float32);
HS_FMI3_GETSET(Float64);
HS_FMI3_GETSET(Int8);
HS_FMI3_GETSET(UInt8);
HS_FMI3_GETSET(Int16);
HS_FMI3_GETSET(UInt16);
HS_FMI3_GETSET(Int32);
HS_FMI3_GETSET(UInt32);
HS_FMI3_GETSET(Int64);
HS_FMI3_GETSET(UInt64);
HS_FMI3_GETSET(Boolean);
HS_FMI3_GETSET(String);
HS_FMI3_FN(fmi3Status, fmi3GetBinary,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
	    fmi3Binary values[], size_t nValues));
HS_FMI3_FN(fmi3Status, fmi3SetBinary,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
	    const fmi3Binary values[], size_t nValues));
HS_FMI3_FN(fmi3Status, fmi3GetClock,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]));
HS_FMI3_FN(fmi3Status, fmi3SetClock,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]));

HS_FMI3_FN(fmi3Status, fmi3GetNumberOfVariableDependencies,
	   (fmi3Instance, fmi3ValueReference vr, size_t *nDependencies));
HS_FMI3_FN(fmi3Status, fmi3GetVariableDependencies,
	   (fmi3Instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
	    fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
	    fmi3DependencyKind dependencyKinds[], size_t nDependencies));

HS_FMI3_FN(fmi3Status, fmi3GetFMUState, (fmi3Instance, fmi3FMUState *state));
HS_FMI3_FN(fmi3Status, fmi3SetFMUState, (fmi3Instance, fmi3FMUState state));
HS_FMI3_FN(fmi3Status, fmi3FreeFMUState, (fmi3Instance, fmi3FMUState *state));
HS_FMI3_FN(fmi3Status, fmi3SerializedFMUStateSize,
	   (fmi3Instance, fmi3FMUState state, size_t *size));
HS_FMI3_FN(fmi3Status, fmi3SerializeFMUState,
	   (fmi3Instance, fmi3FMUState state, fmi3Byte serializedState[], size_t size));
HS_FMI3_FN(fmi3Status, fmi3DeserializeFMUState,
	   (fmi3Instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *state));

HS_FMI3_FN(fmi3Status, fmi3GetDirectionalDerivative,
	   (fmi3Instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
	    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
	    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity));
HS_FMI3_FN(fmi3Status, fmi3GetAdjointDerivative,
	   (fmi3Instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
	    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
	    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity));

HS_FMI3_FN(fmi3Status, fmi3EnterConfigurationMode, (fmi3Instance));
HS_FMI3_FN(fmi3Status, fmi3ExitConfigurationMode, (fmi3Instance));
HS_FMI3_FN(fmi3Status, fmi3GetIntervalDecimal,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
	    fmi3IntervalQualifier qualifiers[]));
HS_FMI3_FN(fmi3Status, fmi3GetIntervalFraction,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
	    fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]));
HS_FMI3_FN(fmi3Status, fmi3GetShiftDecimal,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]));
HS_FMI3_FN(fmi3Status, fmi3GetShiftFraction,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
	    fmi3UInt64 resolutions[]));
HS_FMI3_FN(fmi3Status, fmi3SetIntervalDecimal,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr,
	    const fmi3Float64 intervals[]));
HS_FMI3_FN(fmi3Status, fmi3SetIntervalFraction,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
	    const fmi3UInt64 resolutions[]));
HS_FMI3_FN(fmi3Status, fmi3SetShiftDecimal,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]));
HS_FMI3_FN(fmi3Status, fmi3SetShiftFraction,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
	    const fmi3UInt64 resolutions[]));
HS_FMI3_FN(fmi3Status, fmi3EvaluateDiscreteStates, (fmi3Instance));
HS_FMI3_FN(fmi3Status, fmi3UpdateDiscreteStates,
	   (fmi3Instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
	    fmi3Boolean *nominalsOfContinuousStatesChanged,
	    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
	    fmi3Float64 *nextEventTime));

/* Model Exchange */
HS_FMI3_FN(fmi3Status, fmi3EnterContinuousTimeMode, (fmi3Instance));
HS_FMI3_FN(fmi3Status, fmi3CompletedIntegratorStep,
	   (fmi3Instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
	    fmi3Boolean *terminateSimulation));
HS_FMI3_FN(fmi3Status, fmi3SetTime, (fmi3Instance, fmi3Float64 time));
HS_FMI3_FN(fmi3Status, fmi3SetContinuousStates,
	   (fmi3Instance, const fmi3Float64 continuousStates[], size_t nContinuousStates));
HS_FMI3_FN(fmi3Status, fmi3GetContinuousStateDerivatives,
	   (fmi3Instance, fmi3Float64 derivatives[], size_t nContinuousStates));
HS_FMI3_FN(fmi3Status, fmi3GetEventIndicators,
	   (fmi3Instance, fmi3Float64 eventIndicators[], size_t nEventIndicators));
HS_FMI3_FN(fmi3Status, fmi3GetContinuousStates,
	   (fmi3Instance, fmi3Float64 continuousStates[], size_t nContinuousStates));
HS_FMI3_FN(fmi3Status, fmi3GetNominalsOfContinuousStates,
	   (fmi3Instance, fmi3Float64 nominals[], size_t nContinuousStates));
HS_FMI3_FN(fmi3Status, fmi3GetNumberOfEventIndicators, (fmi3Instance, size_t *nEventIndicators));
HS_FMI3_FN(fmi3Status, fmi3GetNumberOfContinuousStates, (fmi3Instance, size_t *nContinuousStates));

/* Co-Simulation */
HS_FMI3_FN(fmi3Status, fmi3EnterStepMode, (fmi3Instance));
HS_FMI3_FN(fmi3Status, fmi3GetOutputDerivatives,
	   (fmi3Instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
	    fmi3Float64 values[], size_t nValues));
HS_FMI3_FN(fmi3Status, fmi3DoStep,
	   (fmi3Instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
	    fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
	    fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
	    fmi3Float64 *lastSuccessfulTime));

/* Scheduled Execution */
HS_FMI3_FN(fmi3Status, fmi3ActivateModelPartition,
	   (fmi3Instance, fmi3ValueReference clockReference, fmi3Float64 activationTime));

#ifdef __cplusplus
}
#endif
#endif
