/*
 * The FMI 3.0 functions of the loader that are not plain forwarders:
 * fmi3GetVersion (answered without loading anything) and the instantiation
 * functions, which load Python and the pythonfmu binary first.  Included by
 * the generated loader_fmi3.c.
 */
#include "loader_common.inc"

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

static void log_refusal(fmi3InstanceEnvironment environment, fmi3LogMessageCallback log,
                        fmi3String instance_name, const char *why)
{
    if (log)
        log(environment, fmi3Error, "logStatusError", why);  /* not a format in FMI 3 */
    else
        fprintf(stderr, "[%s] error: %s\n", instance_name ? instance_name : "", why);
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
    return p_fmi3InstantiateCoSimulation(
        instanceName, instantiationToken, resourcePath, visible, loggingOn, eventModeUsed,
        earlyReturnAllowed, requiredIntermediateVariables, nRequiredIntermediateVariables,
        instanceEnvironment, logMessage, intermediateUpdate);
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
    return p_fmi3InstantiateModelExchange(instanceName, instantiationToken, resourcePath,
                                          visible, loggingOn, instanceEnvironment, logMessage);
}
#endif

#ifdef HAVE_fmi3InstantiateScheduledExecution
EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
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
