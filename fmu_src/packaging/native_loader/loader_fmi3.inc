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
 * The logger of each live instance, for the functions the loader answers itself
 * (REFUSE_*: pythonfmu3 implements them by throwing a C++ exception through the
 * C interface, which aborts the host).
 */
typedef struct Known {
    fmi3Instance instance;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    struct Known *next;
} Known;

static Known *known;
static pthread_mutex_t known_lock = PTHREAD_MUTEX_INITIALIZER;

static fmi3Instance remember_instance(fmi3Instance instance, fmi3InstanceEnvironment environment,
                                      fmi3LogMessageCallback log)
{
    Known *entry = instance ? malloc(sizeof *entry) : NULL;
    if (entry) {
        *entry = (Known){instance, environment, log, NULL};
        pthread_mutex_lock(&known_lock);
        entry->next = known;
        known = entry;
        pthread_mutex_unlock(&known_lock);
    }
    return instance;
}

static void forget_instance(fmi3Instance instance)
{
    pthread_mutex_lock(&known_lock);
    for (Known **p = &known; *p; p = &(*p)->next) {
        if ((*p)->instance == instance) {
            Known *gone = *p;
            *p = gone->next;
            free(gone);
            break;
        }
    }
    pthread_mutex_unlock(&known_lock);
}

static void refuse(fmi3Instance instance, const char *function, const char *reason)
{
    char why[512];
    snprintf(why, sizeof why, "%s refused: %s", function, reason);
    fmi3InstanceEnvironment environment = NULL;
    fmi3LogMessageCallback log = NULL;
    pthread_mutex_lock(&known_lock);
    for (Known *k = known; k; k = k->next) {
        if (k->instance == instance) {
            environment = k->environment;
            log = k->log;
            break;
        }
    }
    pthread_mutex_unlock(&known_lock);
    log_refusal(environment, log, "", why);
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
    return remember_instance(p_fmi3InstantiateCoSimulation(
        instanceName, instantiationToken, resourcePath, visible, loggingOn, eventModeUsed,
        earlyReturnAllowed, requiredIntermediateVariables, nRequiredIntermediateVariables,
        instanceEnvironment, logMessage, intermediateUpdate), instanceEnvironment, logMessage);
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
    return remember_instance(
        p_fmi3InstantiateModelExchange(instanceName, instantiationToken, resourcePath, visible,
                                       loggingOn, instanceEnvironment, logMessage),
        instanceEnvironment, logMessage);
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
