/*
 * status_host: calls that an FMU must refuse, in a native host that reads only
 * the returned statuses (no Python, no fmpy: what a C tool such as fmuCheck sees).
 *
 *   status_host FMU_DIR MODEL_ID TOKEN VR_M2 VR_TAU VR_THETA1
 *
 * FMU_DIR the extracted FMU; MODEL_ID its model identifier; TOKEN the GUID (FMI 2.0)
 * or instantiation token (FMI 3.0); VR_* value references of a fixed parameter, the
 * input and an output.  Compiled with -DFMI_VERSION=2 or 3 (default 2), against the
 * FMI headers of that version.
 *
 * stdout: one line per call, "NAME STATUS" (STATUS the integer returned: 0 ok,
 * 1 warning, 2 discard, 3 error, 4 fatal).  stderr: the FMU's log messages.
 * Exit status: 0 the sequence ran (whatever the statuses); 3 the binary cannot be
 * loaded or instantiated.
 *
 * Build: gcc -std=c99 -Wall -Wextra -O2 -DFMI_VERSION=2 -I <fmpy>/c-code
 *        status_host.c -o status_host2 -ldl
 */

#include "platform.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef FMI_VERSION
#define FMI_VERSION 2
#endif

#if FMI_VERSION == 2
#include "fmi2FunctionTypes.h"
#define PLATFORM HOST_FMI2_PLATFORM
#else
#include "fmi3FunctionTypes.h"
#define PLATFORM HOST_FMI3_PLATFORM
#endif

#define HOST_NAME "status_host"
#include "host_common.h"

#if FMI_VERSION == 2
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s] %d %s: %s\n", instance ? instance : "", (int)status,
            category ? category : "", message ? message : "");
}
#else
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    (void)env;
    fprintf(stderr, "[fmu] %d %s: %s\n", (int)status, category ? category : "",
            message ? message : "");
}
#endif

int main(int argc, char **argv)
{
    if (argc != 7) {
        fprintf(stderr, "usage: status_host FMU_DIR MODEL_ID TOKEN VR_M2 VR_TAU VR_THETA1\n");
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *token = argv[3];
    unsigned m2 = (unsigned)strtoul(argv[4], NULL, 10), tau = (unsigned)strtoul(argv[5], NULL, 10);
    unsigned theta1 = (unsigned)strtoul(argv[6], NULL, 10), unknown = 999999;
    char path[4096], resources[4200];
    snprintf(path, sizeof path,
             "%s" HOST_SEP "binaries" HOST_SEP "%s" HOST_SEP "%s" HOST_LIB_SUFFIX, dir,
             host_platform(NULL, PLATFORM), id);
    lib = host_dlopen(path);
    if (!lib) {
        fprintf(stderr, "status_host: %s\n", host_dlerror());
        return 3;
    }
    double one = 1.0, nan_value = NAN, value = 0.0, mass = 0.5;
#if FMI_VERSION == 2
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = SYM(fmi2Instantiate)("s", fmi2CoSimulation, token, resources, &callbacks,
                                           fmi2False, fmi2True);
    if (!c) return 3;
    fmi2GetRealTYPE *get = SYM(fmi2GetReal);
    fmi2SetRealTYPE *set = SYM(fmi2SetReal);
    report("setupExperiment", SYM(fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    report("getReal(unknown)", get(c, &unknown, 1, &value));
    report("setReal(unknown)", set(c, &unknown, 1, &one));
    report("enterInitializationMode", SYM(fmi2EnterInitializationMode)(c));
    report("exitInitializationMode", SYM(fmi2ExitInitializationMode)(c));
    report("setReal(fixed parameter)", set(c, &m2, 1, &mass));
    report("getReal(output)", get(c, &theta1, 1, &value));
    report("setReal(tau = NaN)", set(c, &tau, 1, &nan_value));
    report("doStep(after NaN)", SYM(fmi2DoStep)(c, 0.0, 0.01, fmi2True));
    report("doStep(h = 0)", SYM(fmi2DoStep)(c, 0.0, 0.0, fmi2True));
    double zero = 0.0;
    report("setReal(tau = 0)", set(c, &tau, 1, &zero));
    report("doStep", SYM(fmi2DoStep)(c, 0.0, 0.01, fmi2True));
    report("getReal(output)", get(c, &theta1, 1, &value));
    report("terminate", SYM(fmi2Terminate)(c));
    SYM(fmi2FreeInstance)(c);
#else
    snprintf(resources, sizeof resources, "%s/resources/", dir);
    fmi3Instance c = SYM(fmi3InstantiateCoSimulation)("s", token, resources, fmi3False, fmi3True,
                                                      fmi3False, fmi3False, NULL, 0, NULL,
                                                      logger, NULL);
    if (!c) return 3;
    fmi3GetFloat64TYPE *get = SYM(fmi3GetFloat64);
    fmi3SetFloat64TYPE *set = SYM(fmi3SetFloat64);
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    fmi3DoStepTYPE *step = SYM(fmi3DoStep);
    report("getFloat64(unknown)", get(c, &unknown, 1, &value, 1));
    report("setFloat64(unknown)", set(c, &unknown, 1, &one, 1));
    report("enterInitializationMode",
           SYM(fmi3EnterInitializationMode)(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    report("exitInitializationMode", SYM(fmi3ExitInitializationMode)(c));
    report("setFloat64(fixed parameter)", set(c, &m2, 1, &mass, 1));
    report("getFloat64(output)", get(c, &theta1, 1, &value, 1));
    report("setFloat64(tau = NaN)", set(c, &tau, 1, &nan_value, 1));
    report("doStep(after NaN)", step(c, 0.0, 0.01, fmi3True, &event, &terminate, &early, &last));
    report("doStep(h = 0)", step(c, 0.0, 0.0, fmi3True, &event, &terminate, &early, &last));
    double zero = 0.0;
    report("setFloat64(tau = 0)", set(c, &tau, 1, &zero, 1));
    report("doStep", step(c, 0.0, 0.01, fmi3True, &event, &terminate, &early, &last));
    report("getFloat64(output)", get(c, &theta1, 1, &value, 1));
    report("terminate", SYM(fmi3Terminate)(c));
    SYM(fmi3FreeInstance)(c);
#endif
    return 0;
}
