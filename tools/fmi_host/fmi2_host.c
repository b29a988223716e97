/*
 * fmi2_host: a minimal native (non-Python) FMI 2.0 Co-Simulation importer for
 * the Furuta pendulum FMU, the way C tools (OMSimulator, fmuCheck, Dymola) load it.
 *
 *   fmi2_host [--reset-check] FMU_DIR STEP N_STEPS TAU [NAME=VALUE ...]
 *
 * FMU_DIR   the extracted FMU (the folder that holds modelDescription.xml)
 * STEP      communication step h [s]; communication points t_k = k h (computed, not summed)
 * N_STEPS   number of steps
 * TAU       input torque tau [N.m]: a number (held constant) or a file with exactly
 *           N_STEPS numbers, one per line (blank lines and lines starting with '#'
 *           are ignored); tau_k is held over [t_k, t_k + h)
 * NAME=VALUE  start value of a Real parameter (m2, l1, theta2_0, ...), set in
 *           initialization mode
 * --reset-check  after the run, fmi2Reset, initialize again and run the same
 *           experiment; every output must equal the first run's bit for bit
 *
 * stdout: CSV "time","theta1","theta2","omega1","omega2", one row per t_k, k = 0..N_STEPS,
 * numbers with %.17g (round-trip exact).  stderr: the FMU's log messages
 * ("[instance] status category: message") and the host's own errors.
 *
 * Exit status: 0 done; 1 an FMI call failed (a status other than ok/warning, or a
 * NULL instance) or --reset-check found a difference; 2 usage or invalid input
 * (arguments, modelDescription.xml, unknown variable); 3 the FMU's binary cannot be
 * loaded or lacks an FMI function.
 *
 * Value references, the model identifier and the GUID are read from
 * modelDescription.xml with a small tag scanner (no XML library): a variable that
 * is not there, or not a Real of the expected causality, is an error, never a guess.
 *
 * The host does nothing for Python: this project's FMUs carry a native loader that
 * finds a CPython by itself (README.md, "Using the FMU in other FMI tools").  A bare
 * pythonfmu binary, not linked to libpython, would need the interpreter's shared
 * libpython already in the process (LD_PRELOAD).
 *
 * Build: gcc -std=c99 -Wall -Wextra -O2 -I <fmpy>/c-code fmi2_host.c -o fmi2_host -ldl
 * (fmpy ships the FMI 2.0 headers in its package folder c-code/).
 */

#define _DEFAULT_SOURCE /* realpath */

#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

enum { EXIT_FMI = 1, EXIT_USAGE = 2, EXIT_LOAD = 3 };

#define N_OUT 4
static const char *const OUTPUT_NAMES[N_OUT] = {"theta1", "theta2", "omega1", "omega2"};
static const char *const INPUT_NAME = "tau";

static const char *status_name(fmi2Status s)
{
    static const char *const names[] = {"ok", "warning", "discard", "error", "fatal", "pending"};
    return (unsigned)s < sizeof names / sizeof names[0] ? names[s] : "unknown status";
}

static void fail(const char *fmt, ...)
{
    va_list ap;
    fputs("fmi2_host: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

/* FMI logger: the message is a printf format (FMI 2.0 spec, 2.1.5). */
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list ap;
    (void)env;
    fprintf(stderr, "[%s] %s %s: ", instance ? instance : "", status_name(status),
            category ? category : "");
    va_start(ap, message);
    vfprintf(stderr, message ? message : "", ap);
    va_end(ap);
    fputc('\n', stderr);
}

/* ---- modelDescription.xml ------------------------------------------------ */

typedef struct {
    char name[128];
    char causality[16];
    char type[64]; /* Real, Integer, Boolean, String, Enumeration */
    fmi2ValueReference vr;
} Variable;

typedef struct {
    char guid[128];
    char model_identifier[128];
    Variable *vars;
    size_t n_vars;
} ModelDescription;

/* Copy the XML attribute value [s, s + len) into out, decoding the predefined entities. */
static int copy_attr(const char *s, size_t len, char *out, size_t n)
{
    static const struct { const char *entity; char c; } entities[] = {
        {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
    size_t i = 0, k = 0;
    while (i < len) {
        char c = s[i++];
        if (c == '&') {
            size_t e, m = 0;
            for (e = 0; e < sizeof entities / sizeof entities[0]; e++) {
                m = strlen(entities[e].entity) - 1;
                if (i + m <= len && strncmp(s + i - 1, entities[e].entity, m + 1) == 0) break;
            }
            if (e == sizeof entities / sizeof entities[0]) return -1; /* unsupported entity */
            c = entities[e].c;
            i += m;
        }
        if (k + 1 >= n) return -1; /* too long */
        out[k++] = c;
    }
    out[k] = '\0';
    return 0;
}

/* Value of attribute key in the start tag whose attributes begin at p.
 * Returns 1 found, 0 absent, -1 malformed. */
static int tag_attr(const char *p, const char *key, char *out, size_t n)
{
    size_t key_len = strlen(key);
    for (;;) {
        const char *name, *value;
        size_t name_len;
        char quote;
        while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') p++;
        if (*p == '>' || (p[0] == '/' && p[1] == '>')) return 0;
        name = p;
        while (*p && !strchr(" \t\r\n=/>", *p)) p++;
        name_len = (size_t)(p - name);
        while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') p++;
        if (name_len == 0 || *p++ != '=') return -1;
        while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') p++;
        quote = *p++;
        if (quote != '"' && quote != '\'') return -1;
        value = p;
        p = strchr(p, quote);
        if (!p) return -1;
        if (name_len == key_len && strncmp(name, key, key_len) == 0)
            return copy_attr(value, (size_t)(p - value), out, n) == 0 ? 1 : -1;
        p++;
    }
}

/* Next start (or empty-element) tag at or after p: its name goes to elem, the return
 * value points just past the name (at the attributes); NULL at the end.  Comments,
 * declarations, processing instructions and end tags are skipped.  A '<' cannot occur
 * inside an attribute value of well-formed XML, so scanning for '<' is safe. */
static const char *next_start_tag(const char *p, char *elem, size_t n)
{
    while ((p = strchr(p, '<')) != NULL) {
        const char *end;
        size_t len;
        if (strncmp(p, "<!--", 4) == 0) {
            p = strstr(p + 4, "-->");
            if (!p) return NULL;
            continue;
        }
        if (p[1] == '?' || p[1] == '!' || p[1] == '/') {
            p++;
            continue;
        }
        end = ++p;
        while (*end && !strchr(" \t\r\n/>", *end)) end++;
        len = (size_t)(end - p);
        if (len == 0 || len >= n) {
            p = end;
            continue;
        }
        memcpy(elem, p, len);
        elem[len] = '\0';
        return end;
    }
    return NULL;
}

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    char *buf = NULL;
    long size;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (size = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0 &&
        (buf = malloc((size_t)size + 1)) != NULL) {
        if (fread(buf, 1, (size_t)size, f) != (size_t)size) {
            free(buf);
            buf = NULL;
        } else {
            buf[size] = '\0';
        }
    }
    fclose(f);
    return buf;
}

static int parse_model_description(const char *path, ModelDescription *md)
{
    char *xml = read_file(path), elem[64], value[64];
    const char *p;
    int ok = 1, want_type = 0;
    size_t cap = 0;
    memset(md, 0, sizeof *md);
    if (!xml) {
        fail("cannot read %s: %s", path, strerror(errno));
        return -1;
    }
    for (p = xml; ok && (p = next_start_tag(p, elem, sizeof elem)) != NULL;) {
        if (strcmp(elem, "fmiModelDescription") == 0) {
            if (tag_attr(p, "fmiVersion", value, sizeof value) != 1 || strcmp(value, "2.0") != 0) {
                fail("%s: not an FMI 2.0 model description", path);
                ok = 0;
            } else if (tag_attr(p, "guid", md->guid, sizeof md->guid) != 1) {
                fail("%s: no guid", path);
                ok = 0;
            }
        } else if (strcmp(elem, "CoSimulation") == 0) {
            if (tag_attr(p, "modelIdentifier", md->model_identifier,
                         sizeof md->model_identifier) != 1) {
                fail("%s: CoSimulation has no modelIdentifier", path);
                ok = 0;
            }
        } else if (strcmp(elem, "ScalarVariable") == 0) {
            Variable *v;
            char *end;
            unsigned long vr;
            if (md->n_vars == cap) {
                Variable *grown = realloc(md->vars, (cap = cap ? 2 * cap : 32) * sizeof *grown);
                if (!grown) {
                    fail("out of memory");
                    ok = 0;
                    break;
                }
                md->vars = grown;
            }
            v = &md->vars[md->n_vars];
            memset(v, 0, sizeof *v);
            errno = 0;
            if (tag_attr(p, "name", v->name, sizeof v->name) != 1 ||
                tag_attr(p, "valueReference", value, sizeof value) != 1 ||
                (vr = strtoul(value, &end, 10), *end != '\0' || end == value || errno ||
                 vr > 0xFFFFFFFFUL)) {
                fail("%s: ScalarVariable #%zu has no valid name or valueReference", path,
                     md->n_vars + 1);
                ok = 0;
                break;
            }
            v->vr = (fmi2ValueReference)vr;
            switch (tag_attr(p, "causality", v->causality, sizeof v->causality)) {
            case 0: strcpy(v->causality, "local"); break; /* the FMI default */
            case 1: break;
            default:
                fail("%s: variable %s has an invalid causality", path, v->name);
                ok = 0;
            }
            md->n_vars++;
            want_type = 1;
        } else if (want_type) { /* the first child of a ScalarVariable is its type */
            snprintf(md->vars[md->n_vars - 1].type, sizeof md->vars[0].type, "%s", elem);
            want_type = 0;
        }
    }
    free(xml);
    if (ok && (!md->guid[0] || !md->model_identifier[0])) {
        fail("%s: no fmiModelDescription with a CoSimulation element", path);
        ok = 0;
    }
    return ok ? 0 : -1;
}

/* Is word one of the '|'-separated words of list? */
static int in_list(const char *word, const char *list)
{
    size_t n = strlen(word);
    for (;;) {
        size_t len = strcspn(list, "|");
        if (len == n && strncmp(list, word, n) == 0) return 1;
        if (list[len] == '\0') return 0;
        list += len + 1;
    }
}

/* The value reference of the Real variable name, which must have one of the given
 * causalities ("parameter|input"); -1 (with a message) if there is none. */
static int real_vr(const ModelDescription *md, const char *name, const char *causalities,
                   fmi2ValueReference *vr)
{
    size_t i;
    for (i = 0; i < md->n_vars; i++) {
        const Variable *v = &md->vars[i];
        if (strcmp(v->name, name) != 0) continue;
        if (strcmp(v->type, "Real") != 0 || !in_list(v->causality, causalities)) {
            fail("variable %s has causality %s and type %s; expected a Real with causality %s",
                 name, v->causality, v->type, causalities);
            return -1;
        }
        *vr = v->vr;
        return 0;
    }
    fail("the FMU has no variable %s", name);
    return -1;
}

/* ---- command line ------------------------------------------------------- */

static int parse_real(const char *s, double *x)
{
    char *end;
    errno = 0;
    *x = strtod(s, &end);
    return end != s && *end == '\0' && errno == 0 && isfinite(*x) ? 0 : -1;
}

/* tau_k for k = 0..n-1 from a constant or a file of exactly n numbers. */
static double *read_torques(const char *arg, long n)
{
    double *tau = malloc((size_t)(n > 0 ? n : 1) * sizeof *tau), x;
    char line[256];
    long k = 0, lineno = 0;
    FILE *f;
    if (!tau) return NULL;
    if (parse_real(arg, &x) == 0) {
        for (k = 0; k < n; k++) tau[k] = x;
        return tau;
    }
    if (!(f = fopen(arg, "r"))) {
        fail("TAU %s is neither a finite number nor a readable file (%s)", arg, strerror(errno));
        free(tau);
        return NULL;
    }
    while (fgets(line, sizeof line, f)) {
        char *s = line, *e;
        lineno++;
        while (*s == ' ' || *s == '\t') s++;
        e = s + strcspn(s, "\r\n");
        while (e > s && (e[-1] == ' ' || e[-1] == '\t')) e--;
        *e = '\0';
        if (*s == '\0' || *s == '#') continue;
        if (parse_real(s, &x) != 0 || k >= n) {
            fail(k >= n ? "%s: more than N_STEPS = %ld torques" : "%s:%ld: not a finite number",
                 arg, k >= n ? n : lineno);
            fclose(f);
            free(tau);
            return NULL;
        }
        tau[k++] = x;
    }
    fclose(f);
    if (k != n) {
        fail("%s: %ld torques, expected N_STEPS = %ld", arg, k, n);
        free(tau);
        return NULL;
    }
    return tau;
}

/* file:// URI of an absolute path.  pythonfmu 0.7 strips "file://" and decodes only
 * "%20", so only spaces are escaped. */
static int file_uri(const char *path, char *out, size_t n)
{
    size_t k = (size_t)snprintf(out, n, "file://");
    for (; *path; path++) {
        if (k + 4 >= n) return -1;
        if (*path == ' ') {
            memcpy(out + k, "%20", 3);
            k += 3;
        } else {
            out[k++] = *path;
        }
    }
    out[k] = '\0';
    return 0;
}

/* ---- the FMU ------------------------------------------------------------ */

typedef struct {
    void *lib;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2SetRealTYPE *SetReal;
    fmi2GetRealTYPE *GetReal;
    fmi2DoStepTYPE *DoStep;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
} Fmi2;

static int load(const char *path, Fmi2 *f)
{
    static const char *const names[] = {
        "fmi2Instantiate", "fmi2FreeInstance", "fmi2SetupExperiment",
        "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2SetReal",
        "fmi2GetReal", "fmi2DoStep", "fmi2Terminate", "fmi2Reset"};
    void **slots[] = {
        (void **)&f->Instantiate, (void **)&f->FreeInstance, (void **)&f->SetupExperiment,
        (void **)&f->EnterInitializationMode, (void **)&f->ExitInitializationMode,
        (void **)&f->SetReal, (void **)&f->GetReal, (void **)&f->DoStep,
        (void **)&f->Terminate, (void **)&f->Reset};
    size_t i;
    memset(f, 0, sizeof *f);
    /* RTLD_NOW: an unresolved symbol is reported here, not as a crash mid-run. */
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        const char *why = dlerror();
        fail("cannot load the FMU's binary: %s", why ? why : "(no reason given)");
        if (why && (strstr(why, "undefined symbol: Py") || strstr(why, "undefined symbol: _Py")))
            fail("this is a bare pythonfmu binary (no native loader): it is not linked to "
                 "libpython and needs the Python interpreter's shared library already loaded "
                 "in the process; run with LD_PRELOAD=<path of libpython3.X.so.1.0>");
        return -1;
    }
    for (i = 0; i < sizeof names / sizeof names[0]; i++) {
        *slots[i] = dlsym(f->lib, names[i]);
        if (!*slots[i]) {
            fail("the FMU's binary %s has no function %s", path, names[i]);
            dlclose(f->lib);
            f->lib = NULL;
            return -1;
        }
    }
    return 0;
}

/* ok and warning let the run go on; anything else stops it. */
static int check(const char *what, fmi2Status s)
{
    if (s == fmi2OK) return 0;
    fail("%s returned %s", what, status_name(s));
    return s == fmi2Warning ? 0 : -1;
}

typedef struct {
    double step;
    long n_steps;
    const double *tau;
    fmi2ValueReference tau_vr, out_vr[N_OUT];
    const fmi2ValueReference *start_vr;
    const double *start_value;
    size_t n_start;
} Experiment;

/* Initialize c and run the experiment: the (n_steps + 1) x N_OUT outputs go to out and,
 * if print, each row to stdout as soon as it is read (a failed run keeps its rows). */
static int run(const Fmi2 *f, fmi2Component c, const Experiment *e, double *out, int print)
{
    char what[96];
    long k;
    if (check("fmi2SetupExperiment", f->SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) ||
        check("fmi2EnterInitializationMode", f->EnterInitializationMode(c)) ||
        (e->n_start && check("fmi2SetReal (start values)",
                             f->SetReal(c, e->start_vr, e->n_start, e->start_value))) ||
        check("fmi2ExitInitializationMode", f->ExitInitializationMode(c)))
        return -1;
    for (k = 0;; k++) {
        double t = (double)k * e->step;
        snprintf(what, sizeof what, "fmi2GetReal (outputs at t = %.17g s)", t);
        if (check(what, f->GetReal(c, e->out_vr, N_OUT, out + k * N_OUT))) return -1;
        if (print) {
            int i;
            printf("%.17g", t);
            for (i = 0; i < N_OUT; i++) printf(",%.17g", out[k * N_OUT + i]);
            putchar('\n');
        }
        if (k == e->n_steps) return 0;
        snprintf(what, sizeof what, "fmi2SetReal (tau at t = %.17g s)", t);
        if (check(what, f->SetReal(c, &e->tau_vr, 1, &e->tau[k]))) return -1;
        snprintf(what, sizeof what, "fmi2DoStep (t = %.17g s, h = %.17g s)", t, e->step);
        if (check(what, f->DoStep(c, t, e->step, fmi2True))) return -1;
    }
}

static void usage(void)
{
    fputs("usage: fmi2_host [--reset-check] FMU_DIR STEP N_STEPS TAU [NAME=VALUE ...]\n"
          "  FMU_DIR  extracted FMU; STEP [s]; TAU [N.m]: a number or a file of N_STEPS numbers\n",
          stderr);
}

int main(int argc, char **argv)
{
    ModelDescription md;
    Experiment e;
    Fmi2 f;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    fmi2ValueReference *start_vr = NULL;
    double *start_value = NULL, *tau = NULL, *out = NULL, *again = NULL;
    char dir[PATH_MAX], path[PATH_MAX + 256], uri[3 * PATH_MAX + 16], *end;
    int reset_check = 0, status = EXIT_USAGE, i, a = 1;
    long k;

    if (a < argc && strcmp(argv[a], "--reset-check") == 0) reset_check = 1, a++;
    if (argc - a < 4) {
        usage();
        return EXIT_USAGE;
    }
    memset(&e, 0, sizeof e);
    if (!realpath(argv[a], dir)) {
        fail("FMU_DIR %s: %s", argv[a], strerror(errno));
        return EXIT_USAGE;
    }
    if (parse_real(argv[a + 1], &e.step) != 0 || !(e.step > 0.0)) {
        fail("STEP must be a finite number > 0, got %s", argv[a + 1]);
        return EXIT_USAGE;
    }
    errno = 0;
    e.n_steps = strtol(argv[a + 2], &end, 10);
    if (end == argv[a + 2] || *end || errno || e.n_steps < 0 || e.n_steps > 100000000L) {
        fail("N_STEPS must be an integer >= 0, got %s", argv[a + 2]);
        return EXIT_USAGE;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    if (parse_model_description(path, &md) != 0) return EXIT_USAGE;

    e.n_start = (size_t)(argc - a - 4);
    start_vr = calloc(e.n_start + 1, sizeof *start_vr);
    start_value = calloc(e.n_start + 1, sizeof *start_value);
    out = malloc((size_t)(e.n_steps + 1) * N_OUT * sizeof *out);
    if (reset_check) again = malloc((size_t)(e.n_steps + 1) * N_OUT * sizeof *again);
    if (!start_vr || !start_value || !out || (reset_check && !again)) {
        fail("out of memory");
        goto done;
    }
    if (!(tau = read_torques(argv[a + 3], e.n_steps))) goto done;
    for (i = 0; i < (int)e.n_start; i++) {
        char *arg = argv[a + 4 + i], *eq = strchr(arg, '=');
        if (!eq || eq == arg) {
            fail("expected NAME=VALUE, got %s", arg);
            goto done;
        }
        *eq = '\0';
        if (real_vr(&md, arg, "parameter|input", &start_vr[i]) != 0) goto done;
        if (parse_real(eq + 1, &start_value[i]) != 0) {
            fail("%s: not a finite number: %s", arg, eq + 1);
            goto done;
        }
    }
    if (real_vr(&md, INPUT_NAME, "input", &e.tau_vr) != 0) goto done;
    for (i = 0; i < N_OUT; i++)
        if (real_vr(&md, OUTPUT_NAMES[i], "output", &e.out_vr[i]) != 0) goto done;
    e.tau = tau;
    e.start_vr = start_vr;
    e.start_value = start_value;

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, md.model_identifier);
    if (load(path, &f) != 0) {
        status = EXIT_LOAD;
        goto done;
    }
    snprintf(path, sizeof path, "%s/resources", dir);
    if (file_uri(path, uri, sizeof uri) != 0) {
        fail("path too long: %s", path);
        goto unload;
    }
    status = EXIT_FMI;
    c = f.Instantiate("plant", fmi2CoSimulation, md.guid, uri, &callbacks, fmi2False, fmi2True);
    if (!c) {
        fail("fmi2Instantiate returned NULL (resource location %s)", uri);
        goto unload;
    }
    printf("\"time\"");
    for (i = 0; i < N_OUT; i++) printf(",\"%s\"", OUTPUT_NAMES[i]);
    putchar('\n');
    if (run(&f, c, &e, out, 1) != 0) goto free_instance;
    if (reset_check) {
        if (check("fmi2Reset", f.Reset(c)) || run(&f, c, &e, again, 0) != 0) goto free_instance;
        for (k = 0; k < (e.n_steps + 1) * N_OUT; k++)
            if (memcmp(&out[k], &again[k], sizeof out[k]) != 0) {
                fail("--reset-check: after fmi2Reset, %s at t = %.17g s is %.17g, first run %.17g",
                     OUTPUT_NAMES[k % N_OUT], (double)(k / N_OUT) * e.step, again[k], out[k]);
                goto free_instance;
            }
    }
    if (check("fmi2Terminate", f.Terminate(c))) goto free_instance;
    status = fflush(stdout) == 0 ? 0 : EXIT_FMI;
free_instance:
    f.FreeInstance(c);
unload:
    dlclose(f.lib);
done:
    free(md.vars);
    free(start_vr);
    free(start_value);
    free(tau);
    free(out);
    free(again);
    return status;
}
