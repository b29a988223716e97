/*
 * fmi3_host: fmi2_host.c for FMI 3.0 Co-Simulation: the same command line, CSV and
 * exit statuses (see host_cli.h and the header of fmi2_host.c), with the FMI 3.0
 * calls: fmi3InstantiateCoSimulation, fmi3EnterInitializationMode (which takes the
 * start time: there is no setupExperiment), fmi3SetFloat64 / fmi3GetFloat64,
 * fmi3ExitInitializationMode, fmi3DoStep, fmi3Reset, fmi3Terminate.
 *
 *   fmi3_host [--reset-check] [--closed-loop] [--gains K1,K2,K3,K4] [--platform DIR]
 *             FMU_DIR STEP N_STEPS TAU [NAME=VALUE ...]
 *   fmi3_host [--platform DIR] --probe-unknown-vr FMU_DIR [NAME=VALUE ...]
 *
 * Value references are those of the <Float64 name=... valueReference=...> elements of
 * modelDescription.xml's ModelVariables; the token its instantiationToken.  The binary
 * is FMU_DIR/binaries/<x86_64-linux | aarch64-linux | x86_64-windows | x86_64-darwin |
 * aarch64-darwin ...>/MODEL_ID.<so | dll | dylib> (platform.h; --platform DIR or
 * FMI_HOST_PLATFORM choose another folder).  The resource path given to the FMU is the
 * native path of FMU_DIR/resources with a trailing separator (FMI 3.0, 2.3.1).
 *
 * A step that asks to terminate (terminateSimulation) or returns early is an error
 * here: the Furuta plant does neither.
 *
 * Build: gcc -std=c99 -Wall -Wextra -O2 -I <fmpy>/c-code fmi3_host.c -o fmi3_host -ldl
 */

#include "platform.h"

#include "fmi3FunctionTypes.h"

#define HOST_NAME "fmi3_host"
#define HOST_FMI_VERSION 3
#define HOST_VR fmi3ValueReference
#include "host_cli.h"

/* FMI 3.0 logger: the message is already formatted; the environment is the instance name. */
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    fprintf(stderr, "[%s] %s %s: %s\n", env ? (const char *)env : "", status_name(status),
            category ? category : "", message ? message : "");
}

typedef struct {
    host_lib lib;
    fmi3InstantiateCoSimulationTYPE *InstantiateCoSimulation;
    fmi3FreeInstanceTYPE *FreeInstance;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode;
    fmi3SetFloat64TYPE *SetFloat64;
    fmi3GetFloat64TYPE *GetFloat64;
    fmi3DoStepTYPE *DoStep;
    fmi3TerminateTYPE *Terminate;
    fmi3ResetTYPE *Reset;
} Fmi3;

static int load(const char *path, Fmi3 *f)
{
    static const char *const names[] = {
        "fmi3InstantiateCoSimulation", "fmi3FreeInstance", "fmi3EnterInitializationMode",
        "fmi3ExitInitializationMode", "fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep",
        "fmi3Terminate", "fmi3Reset"};
    void **slots[] = {
        (void **)&f->InstantiateCoSimulation, (void **)&f->FreeInstance,
        (void **)&f->EnterInitializationMode, (void **)&f->ExitInitializationMode,
        (void **)&f->SetFloat64, (void **)&f->GetFloat64, (void **)&f->DoStep,
        (void **)&f->Terminate, (void **)&f->Reset};
    memset(f, 0, sizeof *f);
    f->lib = host_dlopen(path);
    if (!f->lib) {
        fail("cannot load the FMU's binary %s: %s", path, host_dlerror());
        explain_load_failure(path);
        return -1;
    }
    return load_functions(&f->lib, path, names, slots, sizeof names / sizeof names[0]);
}

/* ok and warning let the run go on; anything else stops it. */
static int check(const char *what, fmi3Status s)
{
    if (s == fmi3OK) return 0;
    fail("%s returned %s", what, status_name(s));
    return s == fmi3Warning ? 0 : -1;
}

static int initialize(const Fmi3 *f, fmi3Instance c, const Experiment *e)
{
    return check("fmi3EnterInitializationMode",
                 f->EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0)) ||
           (e->n_start && check("fmi3SetFloat64 (start values)",
                                f->SetFloat64(c, e->start_vr, e->n_start, e->start_value,
                                              e->n_start))) ||
           check("fmi3ExitInitializationMode", f->ExitInitializationMode(c))
               ? -1 : 0;
}

/* Initialize c and run the experiment: the (n_steps + 1) x N_OUT outputs go to out and,
 * if print, each row to stdout as soon as it is read (a failed run keeps its rows). */
static int run(const Fmi3 *f, fmi3Instance c, const Experiment *e, double *out, int print)
{
    char what[96];
    long k;
    if (initialize(f, c, e) != 0) return -1;
    for (k = 0;; k++) {
        double t = (double)k * e->step, u;
        fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
        fmi3Float64 last = t;
        snprintf(what, sizeof what, "fmi3GetFloat64 (outputs at t = %.17g s)", t);
        if (check(what, f->GetFloat64(c, e->out_vr, N_OUT, out + k * N_OUT, N_OUT))) return -1;
        if (print) print_row(t, out + k * N_OUT);
        if (k == e->n_steps) return 0;
        u = torque(e, k, out + k * N_OUT);
        snprintf(what, sizeof what, "fmi3SetFloat64 (tau at t = %.17g s)", t);
        if (check(what, f->SetFloat64(c, &e->tau_vr, 1, &u, 1))) return -1;
        snprintf(what, sizeof what, "fmi3DoStep (t = %.17g s, h = %.17g s)", t, e->step);
        if (check(what, f->DoStep(c, t, e->step, fmi3True, &event, &terminate, &early, &last)))
            return -1;
        if (terminate || early) {
            fail("%s: the FMU %s at t = %.17g s", what,
                 terminate ? "asks to terminate the simulation" : "returned early", last);
            return -1;
        }
    }
}

/* --probe-unknown-vr: 0 if fmi3GetFloat64 of an unknown value reference is an error. */
static int probe(const Fmi3 *f, fmi3Instance c, const Experiment *e)
{
    const fmi3ValueReference unknown = UNKNOWN_VR;
    fmi3Float64 value = 0.0;
    fmi3Status s;
    if (initialize(f, c, e) != 0) return EXIT_FMI;
    s = f->GetFloat64(c, &unknown, 1, &value, 1);
    printf("probe vr %u %s %d\n", UNKNOWN_VR, status_name(s), (int)s);
    if (s != fmi3Error)
        fail("fmi3GetFloat64 of the unknown value reference %u returned %s, not error",
             UNKNOWN_VR, status_name(s));
    check("fmi3Terminate", f->Terminate(c));
    return s == fmi3Error ? 0 : EXIT_FMI;
}

int main(int argc, char **argv)
{
    static char instance_name[] = "plant";
    Experiment e;
    Fmi3 f;
    fmi3Instance c;
    double *out = NULL, *again = NULL;
    char path[HOST_PATH_MAX + 512];
    int status;

    host_binary_stdout();
    if ((status = prepare(argc, argv, &e)) != 0) goto done;
    status = EXIT_USAGE;
    out = malloc((size_t)(e.n_steps + 1) * N_OUT * sizeof *out);
    if (e.reset_check) again = malloc((size_t)(e.n_steps + 1) * N_OUT * sizeof *again);
    if (!out || (e.reset_check && !again)) {
        fail("out of memory");
        goto done;
    }
    if (binary_path(&e, HOST_FMI3_PLATFORM, path, sizeof path) != 0) goto done;
    if (binary_missing(path, host_platform(e.platform, HOST_FMI3_PLATFORM)) ||
        load(path, &f) != 0) {
        status = EXIT_LOAD;
        goto done;
    }
    snprintf(path, sizeof path, "%s" HOST_SEP "resources" HOST_SEP, e.dir);
    status = EXIT_FMI;
    c = f.InstantiateCoSimulation(instance_name, e.md.token, path, fmi3False, fmi3True,
                                  fmi3False, fmi3False, NULL, 0,
                                  (fmi3InstanceEnvironment)instance_name, logger, NULL);
    if (!c) {
        fail("fmi3InstantiateCoSimulation returned NULL (resource path %s)", path);
        goto unload;
    }
    if (e.probe) {
        status = probe(&f, c, &e);
        fflush(stdout);
        goto free_instance;
    }
    print_header();
    if (run(&f, c, &e, out, 1) != 0) goto free_instance;
    if (e.reset_check) {
        if (check("fmi3Reset", f.Reset(c)) || run(&f, c, &e, again, 0) != 0) goto free_instance;
        if (!same_runs(&e, out, again)) goto free_instance;
    }
    if (check("fmi3Terminate", f.Terminate(c))) goto free_instance;
    status = fflush(stdout) == 0 ? 0 : EXIT_FMI;
free_instance:
    f.FreeInstance(c);
unload:
    host_dlclose(f.lib);
done:
    free_experiment(&e);
    free(out);
    free(again);
    return status;
}
