/*
 * What the test hosts of tools/fmi_host/ share (status_host.c, misuse_host.c,
 * misuse_host3.c): the FMU's binary, its functions by name, and one line of
 * output per call.  Each host defines HOST_NAME before including this file, and
 * includes platform.h first (the loading calls and the binaries folder).
 */

#ifndef FURUTA_HOST_COMMON_H
#define FURUTA_HOST_COMMON_H

#include "platform.h"

#include <stdio.h>
#include <stdlib.h>

/* The FMU's binary, opened by the host's main. */
static host_lib lib;

/* The function ``name`` of the binary; exit status 3 when it lacks it. */
static void *symbol(const char *name)
{
    void *f = host_dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "%s: the binary lacks %s\n", HOST_NAME, name);
        exit(3);
    }
    return f;
}

#define SYM(name) ((name##TYPE *)symbol(#name))

/* One call and the status it returned, on stdout: "CALL STATUS". */
static void report(const char *call, int status)
{
    printf("%s %d\n", call, status);
    fflush(stdout);
}

#endif
