/*
 * FMI 3.0 of the native edition: Co-Simulation and Model Exchange in one binary.
 *
 * Every function of fmi3Functions.h.  Each checks its instance (NULL: fmi3Error,
 * nothing logged, there is no logger to log through), the state it is called in,
 * its arguments, and hands the work to the shared instance (instance.c), whose
 * messages are the pythonfmu3 edition's.  What the model has no use for (clocks,
 * the integer, Boolean, String and Binary types, configuration mode, partial
 * derivatives, Scheduled Execution) exists and returns fmi3Error with a message;
 * the event handling a model without events needs (fmi3EnterEventMode,
 * fmi3UpdateDiscreteStates, no event indicators) answers OK.  The names are fmi3...
 * without a prefix; build with -fvisibility=hidden so that only these
 * (FMI3_Export) are exported.
 */
#include <stdlib.h>
#include <string.h>

/* The standard's header declares two callbacks without a prototype, `()`. */
#if defined(__clang__)
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Wstrict-prototypes"
#endif
#include "fmi3Functions.h"
#if defined(__clang__)
#pragma clang diagnostic pop
#endif
#include "instance.h"

#define ME_MODES (IN(MODE_INITIALIZATION) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS) \
                  | IN(MODE_TERMINATED) | IN(MODE_REFUSED))
#define NOT_TERMINATED (IN_ANY & ~IN(MODE_TERMINATED))

static void log_fmi3(Instance *inst, Status status, const char *category, const char *message)
{
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)inst->callback;
    logger((fmi3InstanceEnvironment)inst->environment, (fmi3Status)status, category, message);
}

/* The instance, or NULL (then the call returns fmi3Error). */
static Instance *instance_of(fmi3Instance instance)
{
    Instance *inst = (Instance *)instance;
    return inst != NULL && inst->magic == INSTANCE_MAGIC ? inst : NULL;
}

#define INSTANCE(i) Instance *inst = instance_of(i); if (inst == NULL) return fmi3Error
#define ALLOWED(call, mask) \
    if (instance_allowed(inst, call, mask) != STATUS_OK) return fmi3Error
#define CO_SIMULATION(call) \
    if (inst->interface != INTERFACE_CO_SIMULATION) \
        return (fmi3Status)instance_unsupported(inst, call, "not a Co-Simulation instance")
#define MODEL_EXCHANGE(call) \
    if (inst->interface != INTERFACE_MODEL_EXCHANGE) \
        return (fmi3Status)instance_unsupported(inst, call, "not a Model Exchange instance")
#define NOT_NULL(call, p, what) \
    if ((p) == NULL) return (fmi3Status)instance_unsupported(inst, call, what " is NULL")
#define UNSUPPORTED(call, why) \
    INSTANCE(instance); return (fmi3Status)instance_unsupported(inst, call, why)

#if MODEL_HAS_INTEGERS
static const char FLOAT64_ONLY[] = "the FMU has Float64 and Int32 variables only";
#else
static const char FLOAT64_ONLY[] = "the FMU has Float64 variables only";
#endif
static const char NO_CLOCKS[] = "the FMU has no clocks";

/* ---- inquiry, instantiation, lifecycle ------------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    INSTANCE(instance);
    return (fmi3Status)instance_set_debug_logging(inst, "fmi3SetDebugLogging", loggingOn,
                                                  nCategories, categories);
}

static fmi3Instance instantiate(const char *call, Interface interface, fmi3String instanceName,
                                fmi3String instantiationToken, const char *refused,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                fmi3LogMessageCallback logMessage)
{
    char message[MESSAGE_SIZE];
    const char *problem = refused;
    Instance *inst;
    /* The instantiation token is stamped from the archive's content after the binaries
       are built, so the binary cannot know it: any non-NULL token is accepted. */
    if (instanceName == NULL)
        problem = "instanceName is NULL";
    else if (instantiationToken == NULL)
        problem = "instantiationToken is NULL";
    if (problem == NULL) {
        inst = instance_new(3, interface, instanceName, logMessage != NULL ? log_fmi3 : NULL,
                            (void (*)(void))logMessage, instanceEnvironment, loggingOn);
        if (inst != NULL)
            return inst;
        problem = "out of memory";
    }
    if (logMessage != NULL) {
        strcpy(message, call);
        strcat(message, " refused: ");
        strncat(message, problem, sizeof message - strlen(message) - 1);
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", message);
    }
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;  /* may be NULL: the FMU has no resources */
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", INTERFACE_MODEL_EXCHANGE, instanceName,
                       instantiationToken,
                       MODEL_MODEL_EXCHANGE ? NULL
                                            : "the FMU offers Co-Simulation only, not Model "
                                              "Exchange",
                       loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    const char *refused = NULL;
    (void)resourcePath; (void)visible; (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    (void)earlyReturnAllowed;   /* a step never returns early */
    if (eventModeUsed)
        refused = "eventModeUsed: the FMU has no event mode in Co-Simulation (no events)";
    else if (nRequiredIntermediateVariables > 0)
        refused = "the FMU has no intermediate update (requiredIntermediateVariables)";
    return instantiate("fmi3InstantiateCoSimulation", INTERFACE_CO_SIMULATION, instanceName,
                       instantiationToken, refused, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName,
                                               fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption; (void)instanceName;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   MODEL_MODEL_EXCHANGE
                   ? "fmi3InstantiateScheduledExecution refused: the FMU offers Co-Simulation "
                     "and Model Exchange, not Scheduled Execution"
                   : "fmi3InstantiateScheduledExecution refused: the FMU offers Co-Simulation "
                     "only, not Scheduled Execution");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    instance_free(instance_of(instance));
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    INSTANCE(instance);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    return (fmi3Status)instance_enter_initialization(inst, "fmi3EnterInitializationMode",
                                                     startTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)instance_exit_initialization(inst);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    INSTANCE(instance);
    MODEL_EXCHANGE("fmi3EnterEventMode");   /* Co-Simulation without event mode */
    ALLOWED("fmi3EnterEventMode", IN(MODE_EVENT) | IN(MODE_CONTINUOUS));
    inst->d.mode = MODE_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)instance_terminate(inst, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    INSTANCE(instance);
    instance_reset(inst);
    return fmi3OK;
}

/* ---- values ---------------------------------------------------------------------------- */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    INSTANCE(instance);
    return (fmi3Status)instance_get_real(inst, "fmi3GetFloat64", valueReferences,
                                         nValueReferences, values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    INSTANCE(instance);
    ALLOWED("fmi3SetFloat64", NOT_TERMINATED);
    return (fmi3Status)instance_set_real(inst, "fmi3SetFloat64", valueReferences,
                                         nValueReferences, values, nValues);
}

/* The types the model has none of: refused as the pythonfmu3 edition does. */
#define NO_SUCH_TYPE(name, ctype, qual)                                                     \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference valueReferences[],      \
                    size_t nValueReferences, qual ctype values[], size_t nValues)           \
    {                                                                                       \
        (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;        \
        UNSUPPORTED(#name, FLOAT64_ONLY);                                                   \
    }

NO_SUCH_TYPE(fmi3GetFloat32, fmi3Float32, )
NO_SUCH_TYPE(fmi3GetInt8, fmi3Int8, )
NO_SUCH_TYPE(fmi3GetUInt8, fmi3UInt8, )
NO_SUCH_TYPE(fmi3GetInt16, fmi3Int16, )
NO_SUCH_TYPE(fmi3GetUInt16, fmi3UInt16, )
NO_SUCH_TYPE(fmi3GetUInt32, fmi3UInt32, )
NO_SUCH_TYPE(fmi3GetInt64, fmi3Int64, )
NO_SUCH_TYPE(fmi3GetUInt64, fmi3UInt64, )
NO_SUCH_TYPE(fmi3GetBoolean, fmi3Boolean, )
NO_SUCH_TYPE(fmi3GetString, fmi3String, )
NO_SUCH_TYPE(fmi3SetFloat32, fmi3Float32, const)
NO_SUCH_TYPE(fmi3SetInt8, fmi3Int8, const)
NO_SUCH_TYPE(fmi3SetUInt8, fmi3UInt8, const)
NO_SUCH_TYPE(fmi3SetInt16, fmi3Int16, const)
NO_SUCH_TYPE(fmi3SetUInt16, fmi3UInt16, const)

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    INSTANCE(instance);
    return (fmi3Status)instance_get_integer(inst, "fmi3GetInt32", valueReferences,
                                            nValueReferences, (int *)values, nValues);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    INSTANCE(instance);
    ALLOWED("fmi3SetInt32", NOT_TERMINATED);
    return (fmi3Status)instance_set_integer(inst, "fmi3SetInt32", valueReferences,
                                            nValueReferences, (const int *)values, nValues);
}
NO_SUCH_TYPE(fmi3SetUInt32, fmi3UInt32, const)
NO_SUCH_TYPE(fmi3SetInt64, fmi3Int64, const)
NO_SUCH_TYPE(fmi3SetUInt64, fmi3UInt64, const)
NO_SUCH_TYPE(fmi3SetBoolean, fmi3Boolean, const)
NO_SUCH_TYPE(fmi3SetString, fmi3String, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
    UNSUPPORTED("fmi3GetBinary", FLOAT64_ONLY);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
    UNSUPPORTED("fmi3SetBinary", FLOAT64_ONLY);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    (void)valueReferences; (void)nValueReferences; (void)values;
    UNSUPPORTED("fmi3GetClock", NO_CLOCKS);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    (void)valueReferences; (void)nValueReferences; (void)values;
    UNSUPPORTED("fmi3SetClock", NO_CLOCKS);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    UNSUPPORTED("fmi3GetNumberOfVariableDependencies",
                "the dependencies are in the modelDescription only");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    UNSUPPORTED("fmi3GetVariableDependencies",
                "the dependencies are in the modelDescription only");
}

/* ---- FMU state --------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    FmuState *s;
    INSTANCE(instance);
    NOT_NULL("fmi3GetFMUState", FMUState, "FMUState");
    s = instance_get_state(inst, (FmuState *)*FMUState);
    if (s == NULL)
        return (fmi3Status)instance_unsupported(inst, "fmi3GetFMUState", "out of memory");
    *FMUState = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)instance_set_state(inst, "fmi3SetFMUState", (const FmuState *)FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    INSTANCE(instance);
    NOT_NULL("fmi3FreeFMUState", FMUState, "FMUState");
    if (instance_free_state(inst, "fmi3FreeFMUState", (FmuState *)*FMUState) != STATUS_OK)
        return fmi3Error;
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    INSTANCE(instance);
    (void)FMUState;
    NOT_NULL("fmi3SerializedFMUStateSize", size, "size");
    *size = instance_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    INSTANCE(instance);
    return (fmi3Status)instance_serialize(inst, "fmi3SerializeFMUState",
                                          (const FmuState *)FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    FmuState *s;
    INSTANCE(instance);
    NOT_NULL("fmi3DeserializeFMUState", FMUState, "FMUState");
    s = instance_deserialize(inst, "fmi3DeserializeFMUState", serializedState, size,
                             (FmuState *)*FMUState);
    if (s == NULL)
        return fmi3Error;
    *FMUState = s;
    return fmi3OK;
}

/* ---- partial derivatives, configuration, clocks -------------------------------------------- */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    UNSUPPORTED("fmi3GetDirectionalDerivative", "the FMU provides no directional derivatives");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    UNSUPPORTED("fmi3GetAdjointDerivative", "the FMU provides no adjoint derivatives");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    UNSUPPORTED("fmi3EnterConfigurationMode", "the FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    UNSUPPORTED("fmi3ExitConfigurationMode", "the FMU has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    UNSUPPORTED("fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    UNSUPPORTED("fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    UNSUPPORTED("fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    UNSUPPORTED("fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    UNSUPPORTED("fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    UNSUPPORTED("fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    INSTANCE(instance);
    ALLOWED("fmi3EvaluateDiscreteStates", IN(MODE_EVENT) | IN(MODE_STEP));
    return fmi3OK;   /* no discrete states */
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    INSTANCE(instance);
    ALLOWED("fmi3UpdateDiscreteStates", IN(MODE_EVENT));
    /* No events, no discrete states: nothing changes (a NULL out-argument is not written). */
    if (discreteStatesNeedUpdate != NULL) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (nominalsOfContinuousStatesChanged != NULL) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged != NULL) *valuesOfContinuousStatesChanged = fmi3False;
    if (nextEventTimeDefined != NULL) *nextEventTimeDefined = fmi3False;
    if (nextEventTime != NULL) *nextEventTime = 0.0;
    return fmi3OK;
}

/* ---- Model Exchange ------------------------------------------------------------------------ */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    INSTANCE(instance);
    MODEL_EXCHANGE("fmi3EnterContinuousTimeMode");
    ALLOWED("fmi3EnterContinuousTimeMode", IN(MODE_EVENT));
    inst->d.mode = MODE_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    MODEL_EXCHANGE("fmi3CompletedIntegratorStep");
    ALLOWED("fmi3CompletedIntegratorStep", IN(MODE_CONTINUOUS));
    NOT_NULL("fmi3CompletedIntegratorStep", enterEventMode, "enterEventMode");
    NOT_NULL("fmi3CompletedIntegratorStep", terminateSimulation, "terminateSimulation");
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    INSTANCE(instance);
    MODEL_EXCHANGE("fmi3SetTime");
    ALLOWED("fmi3SetTime", IN(MODE_EVENT) | IN(MODE_CONTINUOUS));
    inst->d.time = time;
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    size_t i;
    INSTANCE(instance);
    MODEL_EXCHANGE("fmi3SetContinuousStates");
    ALLOWED("fmi3SetContinuousStates", IN(MODE_CONTINUOUS));
    if (instance_check_states(inst, "fmi3SetContinuousStates", continuousStates,
                              nContinuousStates, MODEL_N_STATES) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < nContinuousStates; ++i)
        inst->d.states[i] = continuousStates[i];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    double dx[MODEL_N_STATES];
    Status status;
    size_t i;
    INSTANCE(instance);
    MODEL_EXCHANGE("fmi3GetContinuousStateDerivatives");
    ALLOWED("fmi3GetContinuousStateDerivatives", ME_MODES);
    if (instance_check_states(inst, "fmi3GetContinuousStateDerivatives", derivatives,
                              nContinuousStates, MODEL_N_STATES) != STATUS_OK)
        return fmi3Error;
    status = instance_derivatives(inst, dx);
    for (i = 0; i < nContinuousStates; ++i)
        derivatives[i] = dx[i];
    return (fmi3Status)status;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    INSTANCE(instance);
    (void)eventIndicators;
    MODEL_EXCHANGE("fmi3GetEventIndicators");
    ALLOWED("fmi3GetEventIndicators", ME_MODES);
    if (nEventIndicators != 0)
        return (fmi3Status)instance_unsupported(inst, "fmi3GetEventIndicators",
                                                "the FMU has no event indicators");
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    size_t i;
    INSTANCE(instance);
    MODEL_EXCHANGE("fmi3GetContinuousStates");
    ALLOWED("fmi3GetContinuousStates", ME_MODES);
    if (instance_check_states(inst, "fmi3GetContinuousStates", continuousStates,
                              nContinuousStates, MODEL_N_STATES) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < nContinuousStates; ++i)
        continuousStates[i] = inst->d.states[i];
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    size_t i;
    INSTANCE(instance);
    MODEL_EXCHANGE("fmi3GetNominalsOfContinuousStates");
    if (instance_check_states(inst, "fmi3GetNominalsOfContinuousStates", nominals,
                              nContinuousStates, MODEL_N_STATES) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < nContinuousStates; ++i)
        nominals[i] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    INSTANCE(instance);
    MODEL_EXCHANGE("fmi3GetNumberOfEventIndicators");
    NOT_NULL("fmi3GetNumberOfEventIndicators", nEventIndicators, "nEventIndicators");
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    INSTANCE(instance);
    MODEL_EXCHANGE("fmi3GetNumberOfContinuousStates");
    NOT_NULL("fmi3GetNumberOfContinuousStates", nContinuousStates, "nContinuousStates");
    *nContinuousStates = MODEL_N_STATES;
    return fmi3OK;
}

/* ---- Co-Simulation ------------------------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    INSTANCE(instance);
    CO_SIMULATION("fmi3EnterStepMode");
    /* Without event mode a Co-Simulation instance is in Step Mode from
       exitInitializationMode on: never in Event Mode, whence this call is made. */
    ALLOWED("fmi3EnterStepMode", IN(MODE_EVENT));
    return fmi3OK;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    UNSUPPORTED("fmi3GetOutputDerivatives", "the FMU provides no output derivatives");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Status status;
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = inst->d.time;
    CO_SIMULATION("fmi3DoStep");
    NOT_NULL("fmi3DoStep", eventHandlingNeeded, "eventHandlingNeeded");
    NOT_NULL("fmi3DoStep", terminateSimulation, "terminateSimulation");
    NOT_NULL("fmi3DoStep", earlyReturn, "earlyReturn");
    NOT_NULL("fmi3DoStep", lastSuccessfulTime, "lastSuccessfulTime");
    status = instance_do_step(inst, currentCommunicationPoint, communicationStepSize);
    *lastSuccessfulTime = inst->d.time;   /* the end of the step, or where it stayed */
    return (fmi3Status)status;
}

/* ---- Scheduled Execution --------------------------------------------------------------------- */

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    UNSUPPORTED("fmi3ActivateModelPartition", "the FMU offers no Scheduled Execution");
}
