/*
 * Included by the generated loader_fmi2.c / loader_fmi3.c after the pointers to
 * the backend's functions and resolve_all(): loading the backend on the first
 * instantiation.
 */
#include <pthread.h>
#include <stdio.h>
#include <string.h>

enum { WHY_SIZE = 8192 };

static pthread_mutex_t resolve_lock = PTHREAD_MUTEX_INITIALIZER;
static int resolved;

/* Load Python and the backend, resolve its functions; 0 with `why` on failure. */
static int ensure_backend(char *why, size_t size)
{
    void *backend = furuta_load_backend(BACKEND_NAME, why, size);
    if (!backend) return 0;
    pthread_mutex_lock(&resolve_lock);
    const char *missing = resolved ? NULL : resolve_all(backend);
    if (!missing) resolved = 1;
    pthread_mutex_unlock(&resolve_lock);
    if (missing) {
        snprintf(why, size, "the FMU's pythonfmu binary %s lacks %s", BACKEND_NAME, missing);
        return 0;
    }
    return 1;
}
