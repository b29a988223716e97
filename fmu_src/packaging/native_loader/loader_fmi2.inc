/*
 * The FMI 2.0 functions of the loader that are not plain forwarders: the
 * version queries (answered without loading anything) and fmi2Instantiate,
 * which loads Python and the pythonfmu binary first.  Included by the
 * generated loader_fmi2.c.
 */
#include "loader_common.inc"

#include <stdarg.h>
#include <stdlib.h>

EXPORT const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

/* The FMI 2.0 logger takes a printf format: '%' in `text` is doubled into `out`. */
static void escape_percent(const char *text, char *out, size_t size)
{
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < size; ++i) {
        if (text[i] == '%') out[j++] = '%';
        out[j++] = text[i];
    }
    out[j] = '\0';
}

static void log_refusal(const fmi2CallbackFunctions *functions, fmi2String instance_name,
                        const char *why)
{
    char escaped[2 * WHY_SIZE];
    escape_percent(why, escaped, sizeof escaped);
    const char *name = instance_name ? instance_name : "";
    if (functions && functions->logger)
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          escaped);
    else
        fprintf(stderr, "[%s] error: %s\n", name, why);
}

/* An instance's callbacks as the backend sees them: the loader's logger in front. */
typedef struct Wrapped {
    Watch watch;                    /* first: a Watch * is a Wrapped * */
    fmi2CallbackFunctions ours;     /* given to the backend, which may keep the pointer */
    fmi2CallbackFunctions host;
} Wrapped;

static void wrapped_logger(fmi2ComponentEnvironment environment, fmi2String instance_name,
                           fmi2Status status, fmi2String category, fmi2String message, ...)
{
    Wrapped *w = environment;
    watch_note(&w->watch, (int)status);
    if (!w->host.logger) return;
    char text[WHY_SIZE], escaped[2 * WHY_SIZE];
    va_list args;
    va_start(args, message);
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-nonliteral"
    vsnprintf(text, sizeof text, message ? message : "", args);
#pragma GCC diagnostic pop
    va_end(args);
    escape_percent(text, escaped, sizeof escaped);
    w->host.logger(w->host.componentEnvironment, instance_name, status, category, escaped);
}

static void wrapped_step_finished(fmi2ComponentEnvironment environment, fmi2Status status)
{
    Wrapped *w = environment;
    if (w->host.stepFinished) w->host.stepFinished(w->host.componentEnvironment, status);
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
    Wrapped *w = functions ? calloc(1, sizeof *w) : NULL;
    if (!w)  /* no callbacks (the backend refuses) or no memory: the host's as they are */
        return p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation,
                                 functions, visible, loggingOn);
    w->host = *functions;
    w->ours = *functions;
    w->ours.logger = wrapped_logger;
    w->ours.stepFinished = functions->stepFinished ? wrapped_step_finished : NULL;
    w->ours.componentEnvironment = w;
    fmi2Component c = p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation,
                                        &w->ours, visible, loggingOn);
    if (!c) {
        free(w);
        return NULL;
    }
    watch_add(&w->watch, c);
    return c;
}

#ifdef HAVE_fmi2FreeInstance
EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (p_fmi2FreeInstance) p_fmi2FreeInstance(c);
    free(watch_remove(c));  /* after: the backend may log while it frees */
}
#endif
