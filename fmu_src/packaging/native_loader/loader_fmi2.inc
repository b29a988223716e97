/*
 * The FMI 2.0 functions of the loader that are not plain forwarders: the
 * version queries (answered without loading anything) and fmi2Instantiate,
 * which loads Python and the pythonfmu binary first.  Included by the
 * generated loader_fmi2.c.
 */
#include "loader_common.inc"

EXPORT const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

/* The FMI 2.0 logger takes a printf format: '%' in the text is doubled. */
static void log_refusal(const fmi2CallbackFunctions *functions, fmi2String instance_name,
                        const char *why)
{
    char escaped[2 * WHY_SIZE];
    size_t j = 0;
    for (size_t i = 0; why[i] && j + 2 < sizeof escaped; ++i) {
        if (why[i] == '%') escaped[j++] = '%';
        escaped[j++] = why[i];
    }
    escaped[j] = '\0';
    const char *name = instance_name ? instance_name : "";
    if (functions && functions->logger)
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          escaped);
    else
        fprintf(stderr, "[%s] error: %s\n", name, why);
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                     fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char why[WHY_SIZE];
    if (!ensure_backend(why, sizeof why)) {
        log_refusal(functions, instanceName, why);
        return NULL;
    }
    return p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions,
                             visible, loggingOn);
}
