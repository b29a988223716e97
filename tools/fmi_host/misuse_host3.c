/*
 * misuse_host3: the sequence of misuse_host.c for an FMI 3.0 Co-Simulation FMU:
 * calls in orders the standard forbids, and a few legal but unusual ones, each
 * call's status printed.
 *
 *   misuse_host3 FMU_DIR MODEL_ID TOKEN VR_INPUT VR_OUTPUT
 *
 * VR_INPUT is a Float64 input the host sets, VR_OUTPUT a Float64 output it reads.
 * stdout: "NAME STATUS" per call (STATUS the integer returned, or "instance" /
 * "null" for an instantiation).  stderr: the FMU's log messages.  Exit status 0
 * when the sequence ran, 3 when the binary cannot be loaded.  Meant to run
 * under valgrind: a crash or an invalid access is the failure it looks for.
 *
 * Build: gcc -std=c99 -Wall -Wextra -O2 -I <fmpy>/c-code misuse_host3.c -o misuse_host3 -ldl
 */

#include "platform.h"

#include <stdio.h>
#include <stdlib.h>

#include "fmi3FunctionTypes.h"

#define HOST_NAME "misuse_host3"
#include "host_common.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    fprintf(stderr, "[%s] %d %s: %s\n", env ? (const char *)env : "", (int)status,
            category ? category : "", message ? message : "");
}

static char resources[4200];
static const char *token;

static fmi3Instance instantiate(const char *name)
{
    fmi3Instance c = SYM(fmi3InstantiateCoSimulation)(
        name, token, resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
        (fmi3InstanceEnvironment)name, logger, NULL);
    printf("instantiate(%s) %s\n", name, c ? "instance" : "null");
    fflush(stdout);
    return c;
}

static void initialize(fmi3Instance c, const char *what)
{
    char name[128];
    snprintf(name, sizeof name, "enterInitializationMode(%s)", what);
    report(name, SYM(fmi3EnterInitializationMode)(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    snprintf(name, sizeof name, "exitInitializationMode(%s)", what);
    report(name, SYM(fmi3ExitInitializationMode)(c));
}

static fmi3Status step(fmi3Instance c, double t, double h)
{
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = 0.0;
    return SYM(fmi3DoStep)(c, t, h, fmi3True, &event, &terminate, &early, &last);
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: misuse_host3 FMU_DIR MODEL_ID TOKEN VR_INPUT VR_OUTPUT\n");
        return 2;
    }
    char path[4096];
    snprintf(path, sizeof path,
             "%s" HOST_SEP "binaries" HOST_SEP "%s" HOST_SEP "%s" HOST_LIB_SUFFIX, argv[1],
             host_platform(NULL, HOST_FMI3_PLATFORM), argv[2]);
    snprintf(resources, sizeof resources, "%s/resources/", argv[1]);
    token = argv[3];
    fmi3ValueReference input = (fmi3ValueReference)strtoul(argv[4], NULL, 10);
    fmi3ValueReference output = (fmi3ValueReference)strtoul(argv[5], NULL, 10);
    fmi3ValueReference unknown = 999999;
    lib = host_dlopen(path);
    if (!lib) {
        fprintf(stderr, "misuse_host3: %s\n", host_dlerror());
        return 3;
    }
    fmi3GetFloat64TYPE *get = SYM(fmi3GetFloat64);
    fmi3SetFloat64TYPE *set = SYM(fmi3SetFloat64);
    double value = 0.0, zero = 0.0;

    report("getFloat64(NULL instance)", get(NULL, &output, 1, &value, 1));
    report("doStep(NULL instance)", step(NULL, 0.0, 0.01));
    SYM(fmi3FreeInstance)(NULL);
    report("freeInstance(NULL) returned", 0);

    fmi3Instance a = instantiate("a");
    if (!a) return 3;
    report("doStep(before initialization)", step(a, 0.0, 0.01));
    report("getFloat64(nvr = 0, NULL arrays)", get(a, NULL, 0, NULL, 0));
    report("setFloat64(nvr = 0, NULL arrays)", set(a, NULL, 0, NULL, 0));
    report("setFloat64(unknown)", set(a, &unknown, 1, &zero, 1));
    initialize(a, "a");
    report("exitInitializationMode(again)", SYM(fmi3ExitInitializationMode)(a));
    report("setFloat64(input)", set(a, &input, 1, &zero, 1));
    report("doStep", step(a, 0.0, 0.01));
    report("reset(mid-run)", SYM(fmi3Reset)(a));
    initialize(a, "a after reset");
    report("doStep(after reset)", step(a, 0.0, 0.01));
    report("getFloat64(after reset)", get(a, &output, 1, &value, 1));

    fmi3FMUState state = NULL;
    report("getFMUState(a)", SYM(fmi3GetFMUState)(a, &state));
    report("terminate", SYM(fmi3Terminate)(a));
    report("getFloat64(after terminate)", get(a, &output, 1, &value, 1));
    report("doStep(after terminate)", step(a, 0.01, 0.01));

    fmi3Instance b = instantiate("b");
    if (!b) return 3;
    initialize(b, "b");
    report("setFMUState(b, a's state)", SYM(fmi3SetFMUState)(b, state));
    report("doStep(b)", step(b, 0.0, 0.01));
    report("freeFMUState(a's state)", SYM(fmi3FreeFMUState)(a, &state));
    SYM(fmi3FreeInstance)(a);

    fmi3Instance c = instantiate("c after a was freed");
    if (!c) return 3;
    initialize(c, "c");
    report("doStep(c)", step(c, 0.0, 0.01));
    report("terminate(b)", SYM(fmi3Terminate)(b));
    report("terminate(c)", SYM(fmi3Terminate)(c));
    SYM(fmi3FreeInstance)(b);
    SYM(fmi3FreeInstance)(c);
    return 0;
}
