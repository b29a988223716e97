/*
 * FMI 2.0 of the native edition: Co-Simulation and Model Exchange in one binary.
 *
 * Every function of fmi2Functions.h; each checks its instance (NULL: fmi2Error,
 * nothing logged, there is no logger to log through), the state it is called in,
 * its arguments, and hands the work to the shared instance (instance.c), whose
 * messages are the pythonfmu FMI 2.0 edition's.  The names are fmi2... without
 * a prefix (FMI2_FUNCTION_PREFIX undefined); build with -fvisibility=hidden so that
 * only these (FMI2_Export) are exported.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "instance.h"

#define ME_MODES (IN(MODE_INITIALIZATION) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS) \
                  | IN(MODE_TERMINATED) | IN(MODE_REFUSED))
#define NOT_TERMINATED (IN_ANY & ~IN(MODE_TERMINATED))

/* fmi2CallbackLogger takes a printf format: a '%' of the message is written "%%". */
static void log_fmi2(Instance *inst, Status status, const char *category, const char *message)
{
    fmi2CallbackLogger logger = (fmi2CallbackLogger)inst->callback;
    char escaped[2 * MESSAGE_SIZE];
    size_t i, j = 0;
    for (i = 0; message[i] != '\0' && j + 2 < sizeof escaped; ++i) {
        if (message[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    logger((fmi2ComponentEnvironment)inst->environment, inst->name, (fmi2Status)status,
           category, escaped);
}

/* The instance of c, or NULL (then the call returns fmi2Error). */
static Instance *instance_of(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    return inst != NULL && inst->magic == INSTANCE_MAGIC ? inst : NULL;
}

#define INSTANCE(c) Instance *inst = instance_of(c); if (inst == NULL) return fmi2Error
#define ALLOWED(call, mask) \
    if (instance_allowed(inst, call, mask) != STATUS_OK) return fmi2Error
#define CO_SIMULATION(call) \
    if (inst->interface != INTERFACE_CO_SIMULATION) \
        return (fmi2Status)instance_unsupported(inst, call, "not a Co-Simulation instance")
#define MODEL_EXCHANGE(call) \
    if (inst->interface != INTERFACE_MODEL_EXCHANGE) \
        return (fmi2Status)instance_unsupported(inst, call, "not a Model Exchange instance")
#define NOT_NULL(call, p, what) \
    if ((p) == NULL) return (fmi2Status)instance_unsupported(inst, call, what " is NULL")

/* ---- common functions ---------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    INSTANCE(c);
    return (fmi2Status)instance_set_debug_logging(inst, "fmi2SetDebugLogging", loggingOn,
                                                  nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    const char *problem = NULL;
    Instance *inst;
    (void)fmuResourceLocation;  /* may be NULL: the FMU has no resources */
    (void)visible;
    if (functions == NULL)
        return NULL;
    /* The GUID is stamped from the archive's content after the binaries are built, so
       the binary cannot know it: any non-NULL GUID is accepted. */
    if (instanceName == NULL)
        problem = "fmi2Instantiate refused: instanceName is NULL";
    else if (fmuGUID == NULL)
        problem = "fmi2Instantiate refused: fmuGUID is NULL";
    else if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange)
        problem = "fmi2Instantiate refused: fmuType is neither fmi2ModelExchange nor fmi2CoSimulation";
    else if (fmuType == fmi2ModelExchange && !MODEL_MODEL_EXCHANGE)
        problem = "fmi2Instantiate refused: the FMU offers Co-Simulation only, not Model Exchange";
    if (problem == NULL) {
        inst = instance_new(2, fmuType == fmi2CoSimulation ? INTERFACE_CO_SIMULATION
                                                           : INTERFACE_MODEL_EXCHANGE,
                            instanceName, functions->logger != NULL ? log_fmi2 : NULL,
                            (void (*)(void))functions->logger, functions->componentEnvironment,
                            loggingOn);
        if (inst != NULL)
            return inst;
        problem = "fmi2Instantiate refused: out of memory";
    }
    if (functions->logger != NULL)
        functions->logger(functions->componentEnvironment,
                          instanceName != NULL ? instanceName : "", fmi2Error,
                          "logStatusError", problem);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c)
{
    instance_free(instance_of(c));
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    INSTANCE(c);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ALLOWED("fmi2SetupExperiment", IN(MODE_INSTANTIATED));
    inst->d.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)instance_enter_initialization(inst, "fmi2EnterInitializationMode",
                                                     inst->d.time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)instance_exit_initialization(inst);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)instance_terminate(inst, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c)
{
    INSTANCE(c);
    instance_reset(inst);
    return fmi2OK;
}

/* ---- values ------------------------------------------------------------------------ */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    INSTANCE(c);
    return (fmi2Status)instance_get_real(inst, "fmi2GetReal", vr, nvr, value, nvr);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    INSTANCE(c);
    if (nvr > 0 && value == NULL)
        return (fmi2Status)instance_unsupported(inst, "fmi2GetInteger", "value is NULL");
    return (fmi2Status)instance_get_integer(inst, "fmi2GetInteger", vr, nvr, value, nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    INSTANCE(c);
    if (nvr > 0 && value == NULL)
        return (fmi2Status)instance_unsupported(inst, "fmi2GetBoolean", "value is NULL");
    return (fmi2Status)instance_check_other_type(inst, "fmi2GetBoolean", "Boolean", vr, nvr,
                                                        0);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    INSTANCE(c);
    if (nvr > 0 && value == NULL)
        return (fmi2Status)instance_unsupported(inst, "fmi2GetString", "value is NULL");
    return (fmi2Status)instance_check_other_type(inst, "fmi2GetString", "String", vr, nvr,
                                                        0);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    INSTANCE(c);
    ALLOWED("fmi2SetReal", NOT_TERMINATED);
    return (fmi2Status)instance_set_real(inst, "fmi2SetReal", vr, nvr, value, nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    INSTANCE(c);
    ALLOWED("fmi2SetInteger", NOT_TERMINATED);
    if (nvr > 0 && value == NULL)
        return (fmi2Status)instance_unsupported(inst, "fmi2SetInteger", "value is NULL");
    return (fmi2Status)instance_set_integer(inst, "fmi2SetInteger", vr, nvr, value, nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    INSTANCE(c);
    ALLOWED("fmi2SetBoolean", NOT_TERMINATED);
    if (nvr > 0 && value == NULL)
        return (fmi2Status)instance_unsupported(inst, "fmi2SetBoolean", "value is NULL");
    return (fmi2Status)instance_check_other_type(inst, "fmi2SetBoolean", "Boolean", vr, nvr,
                                                        1);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    INSTANCE(c);
    ALLOWED("fmi2SetString", NOT_TERMINATED);
    if (nvr > 0 && value == NULL)
        return (fmi2Status)instance_unsupported(inst, "fmi2SetString", "value is NULL");
    return (fmi2Status)instance_check_other_type(inst, "fmi2SetString", "String", vr, nvr,
                                                        1);
}

/* ---- FMU state ---------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    FmuState *s;
    INSTANCE(c);
    NOT_NULL("fmi2GetFMUstate", FMUstate, "FMUstate");
    s = instance_get_state(inst, (FmuState *)*FMUstate);
    if (s == NULL)
        return (fmi2Status)instance_unsupported(inst, "fmi2GetFMUstate", "out of memory");
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    INSTANCE(c);
    return (fmi2Status)instance_set_state(inst, "fmi2SetFMUstate", (const FmuState *)FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    NOT_NULL("fmi2FreeFMUstate", FMUstate, "FMUstate");
    if (instance_free_state(inst, "fmi2FreeFMUstate", (FmuState *)*FMUstate) != STATUS_OK)
        return fmi2Error;
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    INSTANCE(c);
    (void)FMUstate;
    NOT_NULL("fmi2SerializedFMUstateSize", size, "size");
    *size = instance_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    INSTANCE(c);
    return (fmi2Status)instance_serialize(inst, "fmi2SerializeFMUstate",
                                          (const FmuState *)FMUstate,
                                          (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    FmuState *s;
    INSTANCE(c);
    NOT_NULL("fmi2DeSerializeFMUstate", FMUstate, "FMUstate");
    s = instance_deserialize(inst, "fmi2DeSerializeFMUstate",
                             (const unsigned char *)serializedState, size,
                             (FmuState *)*FMUstate);
    if (s == NULL)
        return fmi2Error;
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    INSTANCE(c);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    return (fmi2Status)instance_unsupported(inst, "fmi2GetDirectionalDerivative",
                                            "the FMU provides no directional derivatives");
}

/* ---- Model Exchange --------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    INSTANCE(c);
    MODEL_EXCHANGE("fmi2EnterEventMode");
    ALLOWED("fmi2EnterEventMode", IN(MODE_EVENT) | IN(MODE_CONTINUOUS));
    inst->d.mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    INSTANCE(c);
    MODEL_EXCHANGE("fmi2NewDiscreteStates");
    ALLOWED("fmi2NewDiscreteStates", IN(MODE_EVENT));
    NOT_NULL("fmi2NewDiscreteStates", eventInfo, "eventInfo");
    /* The model has no events and no discrete states. */
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    INSTANCE(c);
    MODEL_EXCHANGE("fmi2EnterContinuousTimeMode");
    ALLOWED("fmi2EnterContinuousTimeMode", IN(MODE_EVENT));
    inst->d.mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    MODEL_EXCHANGE("fmi2CompletedIntegratorStep");
    ALLOWED("fmi2CompletedIntegratorStep", IN(MODE_CONTINUOUS));
    NOT_NULL("fmi2CompletedIntegratorStep", enterEventMode, "enterEventMode");
    NOT_NULL("fmi2CompletedIntegratorStep", terminateSimulation, "terminateSimulation");
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    INSTANCE(c);
    MODEL_EXCHANGE("fmi2SetTime");
    ALLOWED("fmi2SetTime", IN(MODE_EVENT) | IN(MODE_CONTINUOUS));
    inst->d.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    size_t i;
    INSTANCE(c);
    MODEL_EXCHANGE("fmi2SetContinuousStates");
    ALLOWED("fmi2SetContinuousStates", IN(MODE_CONTINUOUS));
    if (instance_check_states(inst, "fmi2SetContinuousStates", x, nx, MODEL_N_STATES) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < nx; ++i)
        inst->d.states[i] = x[i];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    double dx[MODEL_N_STATES];
    Status status;
    size_t i;
    INSTANCE(c);
    MODEL_EXCHANGE("fmi2GetDerivatives");
    ALLOWED("fmi2GetDerivatives", ME_MODES);
    if (instance_check_states(inst, "fmi2GetDerivatives", derivatives, nx, MODEL_N_STATES)
        != STATUS_OK)
        return fmi2Error;
    status = instance_derivatives(inst, dx);
    for (i = 0; i < nx; ++i)
        derivatives[i] = dx[i];
    return (fmi2Status)status;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    INSTANCE(c);
    MODEL_EXCHANGE("fmi2GetEventIndicators");
    ALLOWED("fmi2GetEventIndicators", ME_MODES);
    (void)eventIndicators;
    if (ni != 0)
        return (fmi2Status)instance_unsupported(inst, "fmi2GetEventIndicators",
                                                "the FMU has no event indicators");
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    size_t i;
    INSTANCE(c);
    MODEL_EXCHANGE("fmi2GetContinuousStates");
    ALLOWED("fmi2GetContinuousStates", ME_MODES);
    if (instance_check_states(inst, "fmi2GetContinuousStates", x, nx, MODEL_N_STATES) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < nx; ++i)
        x[i] = inst->d.states[i];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    size_t i;
    INSTANCE(c);
    MODEL_EXCHANGE("fmi2GetNominalsOfContinuousStates");
    if (instance_check_states(inst, "fmi2GetNominalsOfContinuousStates", x_nominal, nx,
                              MODEL_N_STATES) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < nx; ++i)
        x_nominal[i] = 1.0;
    return fmi2OK;
}

/* ---- Co-Simulation ----------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    INSTANCE(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)instance_unsupported(inst, "fmi2SetRealInputDerivatives",
                                            "the FMU does not interpolate inputs");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    INSTANCE(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)instance_unsupported(inst, "fmi2GetRealOutputDerivatives",
                                            "the FMU provides no output derivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    CO_SIMULATION("fmi2DoStep");
    return (fmi2Status)instance_do_step(inst, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    INSTANCE(c);
    CO_SIMULATION("fmi2CancelStep");
    return (fmi2Status)instance_unsupported(inst, "fmi2CancelStep",
                                            "doStep never runs asynchronously");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    INSTANCE(c);
    (void)s; (void)value;
    CO_SIMULATION("fmi2GetStatus");
    return (fmi2Status)instance_unsupported(inst, "fmi2GetStatus",
                                            "doStep never runs asynchronously");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    INSTANCE(c);
    CO_SIMULATION("fmi2GetRealStatus");
    NOT_NULL("fmi2GetRealStatus", value, "value");
    if (s != fmi2LastSuccessfulTime)
        return (fmi2Status)instance_unsupported(inst, "fmi2GetRealStatus",
                                                "only fmi2LastSuccessfulTime is a Real status");
    *value = inst->d.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    INSTANCE(c);
    (void)s; (void)value;
    CO_SIMULATION("fmi2GetIntegerStatus");
    return (fmi2Status)instance_unsupported(inst, "fmi2GetIntegerStatus",
                                            "the FMU has no Integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    INSTANCE(c);
    CO_SIMULATION("fmi2GetBooleanStatus");
    NOT_NULL("fmi2GetBooleanStatus", value, "value");
    if (s != fmi2Terminated)
        return (fmi2Status)instance_unsupported(inst, "fmi2GetBooleanStatus",
                                                "only fmi2Terminated is a Boolean status");
    *value = fmi2False;   /* the FMU never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    INSTANCE(c);
    (void)s; (void)value;
    CO_SIMULATION("fmi2GetStringStatus");
    return (fmi2Status)instance_unsupported(inst, "fmi2GetStringStatus",
                                            "doStep never runs asynchronously");
}
