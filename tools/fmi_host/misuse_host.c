/*
 * misuse_host: an FMI 2.0 host that calls an FMU (the plant, the controller) in
 * orders the standard forbids, and in a few legal but unusual ones, and prints
 * each call's status.
 *
 *   misuse_host FMU_DIR MODEL_ID GUID VR_INPUT VR_OUTPUT
 *
 * VR_INPUT is a Real input the host sets, VR_OUTPUT a Real output it reads
 * (the plant: tau and theta1; the controller: theta1 and tau).
 *
 * stdout: "NAME STATUS" per call (STATUS the integer returned, or "instance" /
 * "null" for an instantiation).  stderr: the FMU's log messages.  Exit status 0
 * when the sequence ran, 3 when the binary cannot be loaded.  Meant to run
 * under valgrind: a crash or an invalid access is the failure it looks for.
 *
 * Build: gcc -std=c99 -Wall -Wextra -O2 -I <fmpy>/c-code misuse_host.c -o misuse_host -ldl
 */

#include "platform.h"

#include <stdio.h>
#include <stdlib.h>

#include "fmi2FunctionTypes.h"

#define HOST_NAME "misuse_host"
#include "host_common.h"

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s] %d %s: %s\n", instance ? instance : "", (int)status,
            category ? category : "", message ? message : "");
}

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
static char resources[4200];
static const char *guid;

static fmi2Component instantiate(const char *name)
{
    fmi2Component c = SYM(fmi2Instantiate)(name, fmi2CoSimulation, guid, resources, &callbacks,
                                           fmi2False, fmi2True);
    printf("instantiate(%s) %s\n", name, c ? "instance" : "null");
    fflush(stdout);
    return c;
}

static void initialize(fmi2Component c, const char *what)
{
    char name[128];
    snprintf(name, sizeof name, "setupExperiment(%s)", what);
    report(name, SYM(fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    snprintf(name, sizeof name, "enterInitializationMode(%s)", what);
    report(name, SYM(fmi2EnterInitializationMode)(c));
    snprintf(name, sizeof name, "exitInitializationMode(%s)", what);
    report(name, SYM(fmi2ExitInitializationMode)(c));
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: misuse_host FMU_DIR MODEL_ID GUID VR_INPUT VR_OUTPUT\n");
        return 2;
    }
    char path[4096];
    snprintf(path, sizeof path,
             "%s" HOST_SEP "binaries" HOST_SEP "%s" HOST_SEP "%s" HOST_LIB_SUFFIX, argv[1],
             host_platform(NULL, HOST_FMI2_PLATFORM), argv[2]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
    guid = argv[3];
    fmi2ValueReference tau = (fmi2ValueReference)strtoul(argv[4], NULL, 10);
    fmi2ValueReference theta1 = (fmi2ValueReference)strtoul(argv[5], NULL, 10);
    fmi2ValueReference unknown = 999999;
    lib = host_dlopen(path);
    if (!lib) {
        fprintf(stderr, "misuse_host: %s\n", host_dlerror());
        return 3;
    }
    fmi2GetRealTYPE *get = SYM(fmi2GetReal);
    fmi2SetRealTYPE *set = SYM(fmi2SetReal);
    fmi2DoStepTYPE *step = SYM(fmi2DoStep);
    double value = 0.0, zero = 0.0;

    report("getReal(NULL component)", get(NULL, &theta1, 1, &value));
    report("doStep(NULL component)", step(NULL, 0.0, 0.01, fmi2True));
    SYM(fmi2FreeInstance)(NULL);
    report("freeInstance(NULL) returned", 0);

    fmi2Component a = instantiate("a");
    if (!a) return 3;
    report("doStep(before initialization)", step(a, 0.0, 0.01, fmi2True));
    report("getReal(nvr = 0, NULL arrays)", get(a, NULL, 0, NULL));
    report("setReal(nvr = 0, NULL arrays)", set(a, NULL, 0, NULL));
    report("setReal(unknown)", set(a, &unknown, 1, &zero));
    initialize(a, "a");
    report("exitInitializationMode(again)", SYM(fmi2ExitInitializationMode)(a));
    report("setReal(tau)", set(a, &tau, 1, &zero));
    report("doStep", step(a, 0.0, 0.01, fmi2True));
    report("reset(mid-run)", SYM(fmi2Reset)(a));
    initialize(a, "a after reset");
    report("doStep(after reset)", step(a, 0.0, 0.01, fmi2True));
    report("getReal(after reset)", get(a, &theta1, 1, &value));

    fmi2FMUstate state = NULL;
    report("getFMUstate(a)", SYM(fmi2GetFMUstate)(a, &state));
    report("terminate", SYM(fmi2Terminate)(a));
    report("getReal(after terminate)", get(a, &theta1, 1, &value));
    report("doStep(after terminate)", step(a, 0.01, 0.01, fmi2True));

    fmi2Component b = instantiate("b");
    if (!b) return 3;
    initialize(b, "b");
    report("setFMUstate(b, a's state)", SYM(fmi2SetFMUstate)(b, state));
    report("doStep(b)", step(b, 0.0, 0.01, fmi2True));
    report("freeFMUstate(a's state)", SYM(fmi2FreeFMUstate)(a, &state));
    SYM(fmi2FreeInstance)(a);

    fmi2Component c = instantiate("c after a was freed");
    if (!c) return 3;
    initialize(c, "c");
    report("doStep(c)", step(c, 0.0, 0.01, fmi2True));
    report("terminate(b)", SYM(fmi2Terminate)(b));
    report("terminate(c)", SYM(fmi2Terminate)(c));
    SYM(fmi2FreeInstance)(b);
    SYM(fmi2FreeInstance)(c);
    return 0;
}
