/*
 * The FMI 3.0 functions of the loader that are not plain forwarders:
 * fmi3GetVersion (answered without loading anything) and the instantiation
 * functions, which load Python and the pythonfmu binary first.  Included by
 * the generated loader_fmi3.c.
 */
#include "loader_common.inc"

#include <stdlib.h>

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

static void log_refusal(fmi3InstanceEnvironment environment, fmi3LogMessageCallback log,
                        fmi3String instance_name, const char *why)
{
    if (log)
        log(environment, fmi3Error, "logStatusError", why);  /* not a format in FMI 3 */
    else
        fprintf(stderr, "[%s] error: %s\n", instance_name ? instance_name : "", why);
}

/*
 * Each live instance's logger.  The backend gets the loader's logger in front of
 * it (with the Known as its environment): errors it logs during a call become
 * the call's status (loader_common.inc); and the functions the loader answers
 * itself (REFUSE_*: pythonfmu3 implements them by throwing a C++ exception
 * through the C interface, which aborts the host) log through it.
 */
typedef struct Known {
    Watch watch;                    /* first: a Watch * is a Known * */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    fmi3IntermediateUpdateCallback intermediate_update;
} Known;

static void known_log(fmi3InstanceEnvironment environment, fmi3Status status,
                      fmi3String category, fmi3String message)
{
    Known *k = environment;
    watch_note(&k->watch, (int)status);
    if (k->log) k->log(k->environment, status, category, message);
}

static Known *new_known(fmi3InstanceEnvironment environment, fmi3LogMessageCallback log)
{
    Known *k = calloc(1, sizeof *k);
    if (k) *k = (Known){{NULL, 0, NULL}, environment, log, NULL};
    return k;
}

/* The backend calls back with the Known as the environment: the host's goes on. */
static void known_intermediate_update(
    fmi3InstanceEnvironment environment, fmi3Float64 intermediateUpdateTime,
    fmi3Boolean intermediateVariableSetRequested, fmi3Boolean intermediateVariableGetAllowed,
    fmi3Boolean intermediateStepFinished, fmi3Boolean canReturnEarly,
    fmi3Boolean *earlyReturnRequested, fmi3Float64 *earlyReturnTime)
{
    Known *k = environment;
    k->intermediate_update(k->environment, intermediateUpdateTime,
                           intermediateVariableSetRequested, intermediateVariableGetAllowed,
                           intermediateStepFinished, canReturnEarly, earlyReturnRequested,
                           earlyReturnTime);
}

/* `instance` as the backend made it; its Known is kept (NULL: freed). */
static fmi3Instance remember_instance(fmi3Instance instance, Known *k)
{
    if (instance && k) watch_add(&k->watch, instance);
    else free(k);
    return instance;
}

static void forget_instance(fmi3Instance instance)
{
    free(watch_remove(instance));
}

static void refuse(fmi3Instance instance, const char *function, const char *reason)
{
    char why[512];
    snprintf(why, sizeof why, "%s refused: %s", function, reason);
    Known *k = (Known *)watch_find(instance);
    log_refusal(k ? k->environment : NULL, k ? k->log : NULL, "", why);
}

#ifdef HAVE_fmi3InstantiateCoSimulation
EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    char why[WHY_SIZE];
    if (!ensure_backend(why, sizeof why)) {
        log_refusal(instanceEnvironment, logMessage, instanceName, why);
        return NULL;
    }
    Known *k = new_known(instanceEnvironment, logMessage);
    if (!k)
        return p_fmi3InstantiateCoSimulation(
            instanceName, instantiationToken, resourcePath, visible, loggingOn, eventModeUsed,
            earlyReturnAllowed, requiredIntermediateVariables, nRequiredIntermediateVariables,
            instanceEnvironment, logMessage, intermediateUpdate);
    k->intermediate_update = intermediateUpdate;
    return remember_instance(p_fmi3InstantiateCoSimulation(
        instanceName, instantiationToken, resourcePath, visible, loggingOn, eventModeUsed,
        earlyReturnAllowed, requiredIntermediateVariables, nRequiredIntermediateVariables,
        k, known_log, intermediateUpdate ? known_intermediate_update : NULL), k);
}
#endif

#ifdef HAVE_fmi3InstantiateModelExchange
EXPORT fmi3Instance fmi3InstantiateModelExchange(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage)
{
    char why[WHY_SIZE];
    if (!ensure_backend(why, sizeof why)) {
        log_refusal(instanceEnvironment, logMessage, instanceName, why);
        return NULL;
    }
    Known *k = new_known(instanceEnvironment, logMessage);
    if (!k)
        return p_fmi3InstantiateModelExchange(instanceName, instantiationToken, resourcePath,
                                              visible, loggingOn, instanceEnvironment,
                                              logMessage);
    return remember_instance(
        p_fmi3InstantiateModelExchange(instanceName, instantiationToken, resourcePath, visible,
                                       loggingOn, k, known_log), k);
}
#endif

#ifdef HAVE_fmi3InstantiateScheduledExecution
EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
#ifdef REFUSE_fmi3InstantiateScheduledExecution
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    log_refusal(instanceEnvironment, logMessage, instanceName,
                "fmi3InstantiateScheduledExecution refused: "
                REFUSE_fmi3InstantiateScheduledExecution);
    return NULL;
#endif
    char why[WHY_SIZE];
    if (!ensure_backend(why, sizeof why)) {
        log_refusal(instanceEnvironment, logMessage, instanceName, why);
        return NULL;
    }
    return p_fmi3InstantiateScheduledExecution(instanceName, instantiationToken, resourcePath,
                                               visible, loggingOn, instanceEnvironment,
                                               logMessage, clockUpdate, lockPreemption,
                                               unlockPreemption);
}
#endif
