/*
 * The instance of the native edition: see instance.h.  Its messages are those of the
 * pythonfmu editions' adapters (fmu_src/embedded/furuta_fmi/{slave,lifecycle,fmi2,fmi3}.py), with
 * Python's repr of the numbers (pyrepr.h); a model's refusals and their messages are
 * the model's generated C (model.h's model_*_problem).
 */
/* No fused multiply-add: the arithmetic is Python's, operation by operation (build with
   -ffp-contract=off too: GCC ignores this pragma). */
#if defined(__clang__) || !defined(__GNUC__)
#pragma STDC FP_CONTRACT OFF
#endif

#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pyrepr.h"

const char *const LOG_CATEGORIES[LOG_CATEGORY_COUNT] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"};
#define LOG_ALL_BIT (1u << 4)
#define ALL_CATEGORIES ((1u << LOG_CATEGORY_COUNT) - 1u)

static const char *const MODE_NAMES[MODE_COUNT] = {
    "Instantiated", "Initialization Mode", "Step Mode", "Event Mode", "Continuous-Time Mode",
    "Refused (initialization was refused)", "Terminated"};

/* What a refused set says after its problem (furuta_fmi.fmi2 and fmi3: nothing is set). */
static const char NOTHING_SET[] = "; nothing set";
/* Why a step is refused before initialization / after terminate (lifecycle.py). */
static const char NOT_INITIALIZED[] = "not initialized";
static const char TERMINATED[] = "terminated";

/* ---- small helpers -------------------------------------------------------- */

static int before_initialization(int mode)
{
    return mode == MODE_INSTANTIATED || mode == MODE_INITIALIZATION;
}

static int stepping(int mode)
{
    return mode == MODE_STEP || mode == MODE_EVENT || mode == MODE_CONTINUOUS;
}

const char *mode_name(int mode)
{
    return mode >= 0 && mode < MODE_COUNT ? MODE_NAMES[mode] : "an unknown state";
}

const char *lifecycle_name(int mode)
{
    if (before_initialization(mode))
        return "instantiated";
    if (stepping(mode))
        return "stepping";
    return mode == MODE_REFUSED ? "refused" : "terminated";
}

static void copy_text(char *dst, size_t size, const char *src)
{
    size_t n = strlen(src);
    if (n >= size)
        n = size - 1;
    memcpy(dst, src, n);
    dst[n] = '\0';
}

/* ---- the instance ------------------------------------------------------------ */

static void start_values(InstanceData *d)
{
    int i;
    memset(d, 0, sizeof *d);
    for (i = 0; i < MODEL_N_PARAMETERS; ++i)
        d->parameters[i] = MODEL_PARAMETERS[i].start;
    for (i = 0; i < MODEL_N_STATES; ++i) {
        d->initial[i] = MODEL_STATES[i].start;
        d->states[i] = MODEL_STATES[i].start;  /* an output follows its initial value */
        d->held[i] = MODEL_STATES[i].start;
    }
    for (i = 0; i < MODEL_N_INPUTS; ++i)
        d->inputs[i] = MODEL_INPUTS[i].start;
    d->time = 0.0;
    d->mode = MODE_INSTANTIATED;
    d->refusal[0] = '\0';
}

Instance *instance_new(int fmi_version, Interface interface, const char *name,
                       InstanceLogger logger, void (*callback)(void), void *environment,
                       int logging_on)
{
    Instance *inst = (Instance *)calloc(1, sizeof *inst);
    size_t n;
    if (inst == NULL)
        return NULL;
    n = strlen(name);
    inst->name = (char *)malloc(n + 1);
    if (inst->name == NULL) {
        free(inst);
        return NULL;
    }
    memcpy(inst->name, name, n + 1);
    inst->fmi_version = fmi_version;
    inst->interface = interface;
    inst->logger = logger;
    inst->callback = callback;
    inst->environment = environment;
    inst->logging_on = logging_on != 0;
    inst->categories = logging_on ? ALL_CATEGORIES : 0u;
    inst->magic = INSTANCE_MAGIC;
    start_values(&inst->d);
    model_parameters(inst->d.parameters, &inst->built);
    return inst;
}

void instance_free(Instance *inst)
{
    if (inst == NULL)
        return;
    inst->magic = 0u;
    free(inst->name);
    free(inst);
}

void instance_reset(Instance *inst)
{
    start_values(&inst->d);
    model_parameters(inst->d.parameters, &inst->built);
}

/* ---- logging ------------------------------------------------------------------- */

static const char *status_category(Status status)
{
    switch (status) {
    case STATUS_WARNING: return LOG_CATEGORIES[0];
    case STATUS_DISCARD: return LOG_CATEGORIES[1];
    case STATUS_ERROR: return LOG_CATEGORIES[2];
    case STATUS_FATAL: return LOG_CATEGORIES[3];
    default: return LOG_CATEGORIES[4];
    }
}

void instance_log(Instance *inst, Status status, const char *format, ...)
{
    char message[MESSAGE_SIZE];
    va_list args;
    if (inst == NULL || inst->logger == NULL)
        return;
    /* Warnings, discards, errors: always (the host must learn why); the rest on request. */
    if (status == STATUS_OK && !(inst->logging_on && (inst->categories & LOG_ALL_BIT)))
        return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    inst->logger(inst, status, status_category(status), message);
}

Status instance_set_debug_logging(Instance *inst, const char *call, int logging_on,
                                  size_t n_categories, const char *const categories[])
{
    size_t i;
    int k;
    unsigned bits = 0u;
    if (n_categories > 0 && categories == NULL) {
        instance_log(inst, STATUS_ERROR, "%s refused: categories is NULL", call);
        return STATUS_ERROR;
    }
    for (i = 0; i < n_categories; ++i) {
        for (k = 0; k < LOG_CATEGORY_COUNT; ++k)
            if (categories[i] != NULL && strcmp(categories[i], LOG_CATEGORIES[k]) == 0)
                break;
        if (k == LOG_CATEGORY_COUNT) {
            instance_log(inst, STATUS_ERROR, "%s refused: unknown log category '%s'", call,
                         categories[i] == NULL ? "(NULL)" : categories[i]);
            return STATUS_ERROR;
        }
        bits |= 1u << k;
    }
    if (n_categories == 0)
        bits = ALL_CATEGORIES;
    inst->logging_on = logging_on != 0;
    if (logging_on)
        inst->categories |= bits;
    else
        inst->categories &= ~bits;
    return STATUS_OK;
}

Status instance_allowed(Instance *inst, const char *call, unsigned allowed)
{
    if (inst->d.mode >= 0 && inst->d.mode < MODE_COUNT && (allowed & IN(inst->d.mode)))
        return STATUS_OK;
    instance_log(inst, STATUS_ERROR, "%s refused: not allowed in state %s", call,
                 mode_name(inst->d.mode));
    return STATUS_ERROR;
}

Status instance_unsupported(Instance *inst, const char *call, const char *why)
{
    instance_log(inst, STATUS_ERROR, "%s refused: %s", call, why);
    return STATUS_ERROR;
}

/* ---- the variables ----------------------------------------------------------- */

const ModelVariable *instance_variables(const Instance *inst, size_t *count)
{
    if (inst->fmi_version == 3) {
        *count = MODEL_FMI3_N_VARIABLES;
        return MODEL_FMI3_VARIABLES;
    }
    *count = MODEL_FMI2_N_VARIABLES;
    return MODEL_FMI2_VARIABLES;
}

static const ModelVariable *variable(const Instance *inst, unsigned vr)
{
    size_t n;
    const ModelVariable *vars = instance_variables(inst, &n);
    return vr < n ? &vars[vr] : NULL;
}

static const char *causality(VariableKind kind)
{
    switch (kind) {
    case VAR_TIME: return "independent";
    case VAR_PARAMETER:
    case VAR_START: return "parameter";
    case VAR_INPUT: return "input";
    case VAR_STATE:
    case VAR_OUTPUT: return "output";
    default: return "local";
    }
}

/* Append text to a message being built in buf[size] (cut at the end of the buffer). */
static void append(char *buf, size_t size, const char *text)
{
    size_t used = strlen(buf);
    if (used + 1 < size)
        copy_text(buf + used, size - used, text);
}

static const char *type_name(const Instance *inst, int integer)
{
    if (inst->fmi_version == 2)
        return integer ? "Integer" : "Real";
    return integer ? "Int32" : "Float64";
}

/* The unknown value references, listed ("unknown value references [7, 99]"), as both
   adapters say it (_access_problem); "" if every one is known. */
static void unknown_references(const Instance *inst, const unsigned vr[], size_t nvr,
                               char *buf, size_t size)
{
    size_t i;
    int first = 1;
    char item[24];
    buf[0] = '\0';
    for (i = 0; i < nvr; ++i) {
        if (variable(inst, vr[i]) != NULL)
            continue;
        if (first)
            append(buf, size, "unknown value references [");
        snprintf(item, sizeof item, first ? "%u" : ", %u", vr[i]);
        append(buf, size, item);
        first = 0;
    }
    if (!first)
        append(buf, size, "]");
}

/* The unknown value references, else the first of another type than `integer`
   ("valueReference 0 is variant, not a Real variable"); "" if there is none. */
static void unknown_problem(const Instance *inst, const unsigned vr[], size_t nvr,
                            int integer, char *buf, size_t size)
{
    size_t i;
    unknown_references(inst, vr, nvr, buf, size);
    for (i = 0; i < nvr && buf[0] == '\0'; ++i) {
        const ModelVariable *v = variable(inst, vr[i]);
        if (v->integer != integer)
            snprintf(buf, size, "valueReference %u is %s, not a %s variable", vr[i], v->name,
                     type_name(inst, integer));
    }
}

static Status check_arrays(Instance *inst, const char *call, const void *vr, size_t nvr,
                           const void *values, size_t nvalues)
{
    if (nvr > 0 && vr == NULL) {
        instance_log(inst, STATUS_ERROR, "%s refused: %s is NULL", call,
                     inst->fmi_version == 2 ? "vr" : "valueReferences");
        return STATUS_ERROR;
    }
    if (nvalues > 0 && values == NULL) {
        instance_log(inst, STATUS_ERROR, "%s refused: %s is NULL", call,
                     inst->fmi_version == 2 ? "value" : "values");
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

/* What computed_outputs found. */
enum { OUTPUTS_UNKNOWN = 0, OUTPUTS_COMPUTED, OUTPUTS_NAN, OUTPUTS_WARNED };

/* The computed outputs (model.py's _computed_output), all at once: with the parameters in
   force; before initialization ends, or after it was refused, with the values set so far
   (NaN while they are invalid), or NaN (!MODEL_OUTPUTS_BEFORE_START).  Where the model
   has no outputs at the state and inputs, OUTPUTS_WARNED and the model's warning in
   `warning` (logged by the caller at every output read, as the Python getters do). */
static int computed_outputs(const Instance *inst, double out[], char *warning, size_t size)
{
    struct ModelParameters params = inst->built;
    const double *x = MODEL_OUTPUTS_SAMPLED ? inst->d.held : inst->d.states;
    if (inst->d.mode == MODE_REFUSED || before_initialization(inst->d.mode)) {
        if (!MODEL_OUTPUTS_BEFORE_START)
            return OUTPUTS_NAN;
        model_setup_problem(inst->d.parameters, inst->d.initial, warning, size);
        if (warning[0] != '\0')
            return OUTPUTS_NAN;
        model_parameters(inst->d.parameters, &params);
    }
    if (model_output_problem(x, inst->d.inputs, &params, warning, size))
        return OUTPUTS_WARNED;
    model_outputs(x, inst->d.inputs, &params, out);
    return OUTPUTS_COMPUTED;
}

Status instance_get_real(Instance *inst, const char *call, const unsigned vr[], size_t nvr,
                         double values[], size_t nvalues)
{
    char problem[MESSAGE_SIZE];
    double dx[MODEL_N_STATES], outputs[MODEL_N_OUTPUTS];
    char warning[MESSAGE_SIZE];
    int have_dx = 0, warned = 0, have_outputs = OUTPUTS_UNKNOWN;
    Status status = STATUS_OK;
    size_t i;
    if (check_arrays(inst, call, vr, nvr, values, nvalues) != STATUS_OK)
        return STATUS_ERROR;
    unknown_problem(inst, vr, nvr, 0, problem, sizeof problem);
    if (problem[0] != '\0') {
        instance_log(inst, STATUS_ERROR, "%s refused: %s", call, problem);
        for (i = 0; i < nvalues; ++i)
            values[i] = NAN;
        return STATUS_ERROR;
    }
    if (nvalues != nvr) {
        instance_log(inst, STATUS_ERROR, "%s refused: %lu value references but %lu values",
                     call, (unsigned long)nvr, (unsigned long)nvalues);
        return STATUS_ERROR;
    }
    for (i = 0; i < nvr; ++i) {
        const ModelVariable *v = variable(inst, vr[i]);
        switch (v->kind) {
        case VAR_TIME: values[i] = inst->d.time; break;
        case VAR_PARAMETER: values[i] = inst->d.parameters[v->index]; break;
        case VAR_START: values[i] = inst->d.initial[v->index]; break;
        case VAR_INPUT: values[i] = inst->d.inputs[v->index]; break;
        case VAR_STATE: values[i] = inst->d.states[v->index]; break;
        case VAR_OUTPUT:   /* computed once per call, however many are asked for */
            if (have_outputs == OUTPUTS_UNKNOWN)
                have_outputs = computed_outputs(inst, outputs, warning, sizeof warning);
            if (have_outputs == OUTPUTS_WARNED) {
                instance_log(inst, STATUS_WARNING, "%s", warning);
                warned = 1;
            }
            values[i] = have_outputs == OUTPUTS_COMPUTED ? outputs[v->index] : NAN;
            break;
        case VAR_DERIVATIVE:
            if (!have_dx) {   /* once per call, however many derivatives are asked for */
                if (instance_derivatives(inst, dx) != STATUS_OK)
                    status = STATUS_ERROR;
                have_dx = 1;
            }
            values[i] = dx[v->index];
            break;
        default: values[i] = NAN; break;
        }
    }
    return status == STATUS_OK && warned ? STATUS_WARNING : status;
}

Status instance_set_real(Instance *inst, const char *call, const unsigned vr[], size_t nvr,
                         const double values[], size_t nvalues)
{
    char problem[MESSAGE_SIZE];
    size_t i;
    if (check_arrays(inst, call, vr, nvr, values, nvalues) != STATUS_OK)
        return STATUS_ERROR;
    unknown_problem(inst, vr, nvr, 0, problem, sizeof problem);
    if (problem[0] == '\0' && nvalues != nvr)
        snprintf(problem, sizeof problem, "%lu value references but %lu values",
                 (unsigned long)nvr, (unsigned long)nvalues);
    for (i = 0; i < nvr && problem[0] == '\0'; ++i) {
        const ModelVariable *v = variable(inst, vr[i]);
        if (v->kind != VAR_PARAMETER && v->kind != VAR_START && v->kind != VAR_INPUT)
            snprintf(problem, sizeof problem, "%s (%s) cannot be set", v->name,
                     causality(v->kind));
        else if (v->kind != VAR_INPUT && !before_initialization(inst->d.mode))
            snprintf(problem, sizeof problem,
                     "%s is a fixed parameter: it can be set before initialization ends",
                     v->name);
    }
    if (problem[0] != '\0') {
        instance_log(inst, STATUS_ERROR, "%s refused: %s%s", call, problem, NOTHING_SET);
        return STATUS_ERROR;
    }
    for (i = 0; i < nvr; ++i) {
        const ModelVariable *v = variable(inst, vr[i]);
        switch (v->kind) {
        case VAR_PARAMETER: inst->d.parameters[v->index] = values[i]; break;
        case VAR_START:
            inst->d.initial[v->index] = values[i];
            inst->d.states[v->index] = values[i];  /* before initialization ends: the output too */
            break;
        case VAR_INPUT:
            inst->d.inputs[v->index] = values[i];
            /* a sampled-data model's outputs are those of the state now */
            memcpy(inst->d.held, inst->d.states, sizeof inst->d.held);
            break;
        default: break;
        }
    }
    return STATUS_OK;
}

Status instance_get_integer(Instance *inst, const char *call, const unsigned vr[], size_t nvr,
                            int values[], size_t nvalues)
{
    char problem[MESSAGE_SIZE];
    size_t i;
    if (check_arrays(inst, call, vr, nvr, values, nvalues) != STATUS_OK)
        return STATUS_ERROR;
    unknown_problem(inst, vr, nvr, 1, problem, sizeof problem);
    if (problem[0] == '\0' && nvalues != nvr)
        snprintf(problem, sizeof problem, "%lu value references but %lu values",
                 (unsigned long)nvr, (unsigned long)nvalues);
    if (problem[0] != '\0') {
        instance_log(inst, STATUS_ERROR, "%s refused: %s", call, problem);
        for (i = 0; i < nvalues; ++i)
            values[i] = 0;
        return STATUS_ERROR;
    }
    for (i = 0; i < nvr; ++i) {   /* only parameters are Integer (model.h) */
        const ModelVariable *v = variable(inst, vr[i]);
        values[i] = v->kind == VAR_PARAMETER ? (int)inst->d.parameters[v->index] : 0;
    }
    return STATUS_OK;
}

Status instance_set_integer(Instance *inst, const char *call, const unsigned vr[], size_t nvr,
                            const int values[], size_t nvalues)
{
    char problem[MESSAGE_SIZE];
    size_t i;
    if (check_arrays(inst, call, vr, nvr, values, nvalues) != STATUS_OK)
        return STATUS_ERROR;
    unknown_problem(inst, vr, nvr, 1, problem, sizeof problem);
    if (problem[0] == '\0' && nvalues != nvr)
        snprintf(problem, sizeof problem, "%lu value references but %lu values",
                 (unsigned long)nvr, (unsigned long)nvalues);
    for (i = 0; i < nvr && problem[0] == '\0'; ++i) {
        const ModelVariable *v = variable(inst, vr[i]);
        if (v->kind != VAR_PARAMETER)
            snprintf(problem, sizeof problem, "%s (%s) cannot be set", v->name,
                     causality(v->kind));
        else if (!before_initialization(inst->d.mode))
            snprintf(problem, sizeof problem,
                     "%s is a fixed parameter: it can be set before initialization ends",
                     v->name);
    }
    if (problem[0] != '\0') {
        instance_log(inst, STATUS_ERROR, "%s refused: %s%s", call, problem, NOTHING_SET);
        return STATUS_ERROR;
    }
    for (i = 0; i < nvr; ++i)
        inst->d.parameters[variable(inst, vr[i])->index] = (double)values[i];
    return STATUS_OK;
}

Status instance_check_other_type(Instance *inst, const char *call, const char *type,
                                 const unsigned vr[], size_t nvr, int setting)
{
    char problem[MESSAGE_SIZE];
    if (nvr > 0 && vr == NULL) {
        instance_log(inst, STATUS_ERROR, "%s refused: vr is NULL", call);
        return STATUS_ERROR;
    }
    if (nvr == 0)
        return STATUS_OK;
    unknown_references(inst, vr, nvr, problem, sizeof problem);
    if (problem[0] == '\0')   /* every variable of the model is a Real or an Integer */
        snprintf(problem, sizeof problem, "valueReference %u is %s, not a %s variable", vr[0],
                 variable(inst, vr[0])->name, type);
    instance_log(inst, STATUS_ERROR, "%s refused: %s%s", call, problem,
                 setting ? NOTHING_SET : "");
    return STATUS_ERROR;
}

/* ---- initialization ------------------------------------------------------------ */

/* Build the model from the variables (slave.py's _build): on a problem enter
   MODE_REFUSED with "<refused>: <problem>", log it and return 0. */
static int build(Instance *inst, const char *refused)
{
    char problem[MESSAGE_SIZE];
    model_setup_problem(inst->d.parameters, inst->d.initial, problem, sizeof problem);
    if (problem[0] != '\0') {
        inst->d.mode = MODE_REFUSED;
        copy_text(inst->d.refusal, sizeof inst->d.refusal, refused);
        append(inst->d.refusal, sizeof inst->d.refusal, ": ");
        append(inst->d.refusal, sizeof inst->d.refusal, problem);
        instance_log(inst, STATUS_ERROR, "%s", inst->d.refusal);
        return 0;
    }
    model_parameters(inst->d.parameters, &inst->built);
    return 1;
}

Status instance_enter_initialization(Instance *inst, const char *call, double start_time)
{
    if (instance_allowed(inst, call, IN(MODE_INSTANTIATED)) != STATUS_OK)
        return STATUS_ERROR;
    inst->d.time = start_time;
    inst->d.mode = MODE_INITIALIZATION;
    return STATUS_OK;
}

Status instance_exit_initialization(Instance *inst)
{
    int i;
    if (inst->d.mode != MODE_INITIALIZATION) {
        /* FMI: only in initialization mode (a second call, after a refusal, ...). */
        instance_log(inst, STATUS_ERROR,
                     "exitInitializationMode refused: the FMU is %s, not in initialization mode",
                     lifecycle_name(inst->d.mode));
        return STATUS_ERROR;
    }
    if (!build(inst, "initialization refused"))
        return STATUS_ERROR;
    for (i = 0; i < MODEL_N_STATES; ++i)
        inst->d.states[i] = inst->d.held[i] = inst->d.initial[i];
    inst->d.refusal[0] = '\0';
    inst->d.mode = inst->interface == INTERFACE_CO_SIMULATION ? MODE_STEP : MODE_EVENT;
    return STATUS_OK;
}

Status instance_terminate(Instance *inst, const char *call)
{
    if (instance_allowed(inst, call, IN(MODE_STEP) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS)
                                         | IN(MODE_REFUSED)) != STATUS_OK)
        return STATUS_ERROR;
    /* No step after terminate (FMI); outputs can still be read. */
    inst->d.mode = MODE_TERMINATED;
    copy_text(inst->d.refusal, sizeof inst->d.refusal, TERMINATED);
    return STATUS_OK;
}

/* ---- doStep: slave.py's take_step (the model's refusals: model.h) -------------- */

Status instance_do_step(Instance *inst, double current_time, double step_size)
{
    char problem[MESSAGE_SIZE];
    double x[MODEL_N_STATES];
    int i;
    if (inst->d.mode != MODE_STEP)
        copy_text(problem, sizeof problem,
                  inst->d.refusal[0] != '\0' ? inst->d.refusal : NOT_INITIALIZED);
    else
        model_step_problem(current_time, step_size, inst->d.time, inst->d.parameters,
                           inst->d.inputs, problem, sizeof problem);
    if (problem[0] == '\0' && MODEL_STEP_NEEDS_OUTPUTS) {
        const double *held = MODEL_OUTPUTS_SAMPLED ? inst->d.held : inst->d.states;
        if (model_output_problem(held, inst->d.inputs, &inst->built, problem,
                                 sizeof problem)) {
            instance_log(inst, STATUS_WARNING, "%s", problem);
            copy_text(problem, sizeof problem, MODEL_NO_OUTPUT_REFUSAL);
        }
    }
    if (problem[0] != '\0') {
        instance_log(inst, STATUS_ERROR, "doStep refused: %s", problem);
        return STATUS_ERROR;
    }
    model_advance(MODEL_OUTPUTS_SAMPLED ? inst->d.held : inst->d.states, inst->d.inputs,
                  &inst->built, step_size, x);
    model_discard_problem(current_time, x, inst->d.inputs, problem, sizeof problem);
    if (problem[0] != '\0') {
        instance_log(inst, STATUS_DISCARD, "%s", problem);
        return STATUS_DISCARD;
    }
    /* A sampled-data model's outputs stay those of the step's start (held). */
    for (i = 0; i < MODEL_N_STATES; ++i)
        inst->d.states[i] = x[i];
    inst->d.time = current_time + step_size;
    return STATUS_OK;
}

/* ---- Model Exchange: the derivatives (the model's refusals: model.h) ------------ */

Status instance_derivatives(Instance *inst, double dx[MODEL_N_STATES])
{
    char problem[MESSAGE_SIZE];
    struct ModelParameters params = inst->built;
    int i;
    problem[0] = '\0';
    if (inst->d.mode == MODE_REFUSED) {
        copy_text(problem, sizeof problem, inst->d.refusal);
    } else if (before_initialization(inst->d.mode)) {
        /* In initialization mode the derivatives are initial unknowns of the
           parameters as they are then. */
        model_setup_problem(inst->d.parameters, inst->d.initial, problem, sizeof problem);
        if (problem[0] == '\0')
            model_parameters(inst->d.parameters, &params);
    }
    if (problem[0] == '\0')
        model_derivative_problem(inst->d.inputs, problem, sizeof problem);
    if (problem[0] != '\0') {
        instance_log(inst, STATUS_ERROR, "derivatives refused: %s", problem);
        for (i = 0; i < MODEL_N_STATES; ++i)
            dx[i] = NAN;
        return STATUS_ERROR;
    }
    model_derivatives(inst->d.states, inst->d.inputs, &params, dx);
    return STATUS_OK;
}

Status instance_check_states(Instance *inst, const char *call, const void *array, size_t n,
                             size_t expected)
{
    if (n > 0 && array == NULL) {
        instance_log(inst, STATUS_ERROR, "%s refused: the array is NULL", call);
        return STATUS_ERROR;
    }
    if (n != expected) {
        instance_log(inst, STATUS_ERROR, "%s refused: %lu states, got %lu values", call,
                     (unsigned long)expected, (unsigned long)n);
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

/* ---- FMU state ----------------------------------------------------------------------- */

#define FMU_STATE_MAGIC 0x464e5331u   /* "FNS1" */

struct FmuState {
    unsigned magic;
    int fmi_version;
    int interface;
    InstanceData d;
};

FmuState *instance_get_state(Instance *inst, FmuState *reuse)
{
    FmuState *s = reuse;
    if (s == NULL || s->magic != FMU_STATE_MAGIC)
        s = (FmuState *)malloc(sizeof *s);
    if (s == NULL)
        return NULL;
    s->magic = FMU_STATE_MAGIC;
    s->fmi_version = inst->fmi_version;
    s->interface = (int)inst->interface;
    s->d = inst->d;
    return s;
}

static const char *interface_name(int interface)
{
    return interface == INTERFACE_CO_SIMULATION ? "Co-Simulation" : "Model Exchange";
}

/* Why a state cannot be restored into this instance ("" if it can). */
static void state_problem(const Instance *inst, int fmi_version, int interface, int mode,
                          char *buf, size_t size)
{
    buf[0] = '\0';
    if (fmi_version != inst->fmi_version)
        snprintf(buf, size, "the FMU state is of an FMI %d.0 instance, this is FMI %d.0",
                 fmi_version, inst->fmi_version);
    else if (interface != (int)inst->interface)
        snprintf(buf, size, "the FMU state is of a %s instance, this is %s",
                 interface_name(interface), interface_name((int)inst->interface));
    else if (mode < 0 || mode >= MODE_COUNT
             || (mode == MODE_STEP && interface != INTERFACE_CO_SIMULATION)
             || ((mode == MODE_EVENT || mode == MODE_CONTINUOUS)
                 && interface != INTERFACE_MODEL_EXCHANGE))
        snprintf(buf, size, "the FMU state has an invalid state number %d", mode);
}

Status instance_set_state(Instance *inst, const char *call, const FmuState *state)
{
    char problem[MESSAGE_SIZE];
    if (state == NULL || state->magic != FMU_STATE_MAGIC) {
        instance_log(inst, STATUS_ERROR, "%s refused: %s", call,
                     state == NULL ? "FMUState is NULL" : "not an FMU state of this FMU");
        return STATUS_ERROR;
    }
    state_problem(inst, state->fmi_version, state->interface, state->d.mode, problem,
                  sizeof problem);
    if (problem[0] != '\0') {
        instance_log(inst, STATUS_ERROR, "%s refused: %s", call, problem);
        return STATUS_ERROR;
    }
    inst->d = state->d;
    inst->d.refusal[REFUSAL_SIZE - 1] = '\0';
    /* A restored state of a stepping instance builds the model again from it (slave.py). */
    if (stepping(inst->d.mode) && !build(inst, "restored state has invalid parameters"))
        return STATUS_ERROR;
    return STATUS_OK;
}

Status instance_free_state(Instance *inst, const char *call, FmuState *state)
{
    if (state == NULL)
        return STATUS_OK;
    if (state->magic != FMU_STATE_MAGIC) {
        instance_log(inst, STATUS_ERROR, "%s refused: not an FMU state of this FMU", call);
        return STATUS_ERROR;
    }
    state->magic = 0u;
    free(state);
    return STATUS_OK;
}

/* The serialized format, little-endian, fixed size:
     0  8 bytes  magic "FNATIVE\0"
     8  u32      format version (SERIAL_VERSION)
    12  u32      total size
    16  u32      fingerprint of the model (identifier, variable tables)
    20  u32      FMI version, interface, mode, N_PARAMETERS, N_STATES, N_INPUTS
    44  f64      parameters, initial values, inputs, states, held states, time
        char[REFUSAL_SIZE]  the refusal message, NUL-terminated */
static const unsigned char SERIAL_MAGIC[8] = {'F', 'N', 'A', 'T', 'I', 'V', 'E', 0};
#define SERIAL_VERSION 2u
#define SERIAL_HEADER 44u
#define SERIAL_DOUBLES (MODEL_N_PARAMETERS + 3 * MODEL_N_STATES + MODEL_N_INPUTS + 1)

size_t instance_serialized_size(void)
{
    return SERIAL_HEADER + 8u * (size_t)SERIAL_DOUBLES + REFUSAL_SIZE;
}

static unsigned fnv(unsigned h, const char *s)
{
    for (; *s != '\0'; ++s)
        h = (h ^ (unsigned char)*s) * 16777619u;
    return (h ^ 0xffu) * 16777619u;
}

static unsigned fingerprint(void)
{
    unsigned h = fnv(2166136261u, MODEL_IDENTIFIER);
    int i;
    for (i = 0; i < MODEL_N_PARAMETERS; ++i)
        h = fnv(h, MODEL_PARAMETERS[i].name);
    for (i = 0; i < MODEL_FMI2_N_VARIABLES; ++i)
        h = fnv(h, MODEL_FMI2_VARIABLES[i].name);
    for (i = 0; i < MODEL_FMI3_N_VARIABLES; ++i)
        h = fnv(h, MODEL_FMI3_VARIABLES[i].name);
    return h & 0xffffffffu;
}

static void put_u32(unsigned char *p, unsigned long v)
{
    int i;
    for (i = 0; i < 4; ++i)
        p[i] = (unsigned char)((v >> (8 * i)) & 0xffu);
}

static unsigned long get_u32(const unsigned char *p)
{
    unsigned long v = 0;
    int i;
    for (i = 3; i >= 0; --i)
        v = (v << 8) | p[i];
    return v;
}

static void put_f64(unsigned char *p, double x)
{
    unsigned long long u;
    int i;
    memcpy(&u, &x, sizeof u);
    for (i = 0; i < 8; ++i)
        p[i] = (unsigned char)((u >> (8 * i)) & 0xffu);
}

static double get_f64(const unsigned char *p)
{
    unsigned long long u = 0;
    double x;
    int i;
    for (i = 7; i >= 0; --i)
        u = (u << 8) | p[i];
    memcpy(&x, &u, sizeof x);
    return x;
}

/* The doubles of InstanceData in serialized order. */
static double *serial_double(InstanceData *d, int k)
{
    if (k < MODEL_N_PARAMETERS)
        return &d->parameters[k];
    k -= MODEL_N_PARAMETERS;
    if (k < MODEL_N_STATES)
        return &d->initial[k];
    k -= MODEL_N_STATES;
    if (k < MODEL_N_INPUTS)
        return &d->inputs[k];
    k -= MODEL_N_INPUTS;
    if (k < MODEL_N_STATES)
        return &d->states[k];
    k -= MODEL_N_STATES;
    if (k < MODEL_N_STATES)
        return &d->held[k];
    return &d->time;
}

Status instance_serialize(Instance *inst, const char *call, const FmuState *state,
                          unsigned char *buffer, size_t size)
{
    size_t need = instance_serialized_size();
    unsigned char *p;
    InstanceData d;
    int k;
    if (state == NULL || state->magic != FMU_STATE_MAGIC) {
        instance_log(inst, STATUS_ERROR, "%s refused: %s", call,
                     state == NULL ? "FMUState is NULL" : "not an FMU state of this FMU");
        return STATUS_ERROR;
    }
    if (buffer == NULL || size < need) {
        instance_log(inst, STATUS_ERROR,
                     "%s refused: the buffer has %lu bytes, a serialized FMU state %lu", call,
                     buffer == NULL ? 0ul : (unsigned long)size, (unsigned long)need);
        return STATUS_ERROR;
    }
    d = state->d;
    memcpy(buffer, SERIAL_MAGIC, 8);
    put_u32(buffer + 8, SERIAL_VERSION);
    put_u32(buffer + 12, (unsigned long)need);
    put_u32(buffer + 16, fingerprint());
    put_u32(buffer + 20, (unsigned long)state->fmi_version);
    put_u32(buffer + 24, (unsigned long)state->interface);
    put_u32(buffer + 28, (unsigned long)d.mode);
    put_u32(buffer + 32, MODEL_N_PARAMETERS);
    put_u32(buffer + 36, MODEL_N_STATES);
    put_u32(buffer + 40, MODEL_N_INPUTS);
    p = buffer + SERIAL_HEADER;
    for (k = 0; k < SERIAL_DOUBLES; ++k, p += 8)
        put_f64(p, *serial_double(&d, k));
    memset(p, 0, REFUSAL_SIZE);
    copy_text((char *)p, REFUSAL_SIZE, d.refusal);
    return STATUS_OK;
}

FmuState *instance_deserialize(Instance *inst, const char *call, const unsigned char *buffer,
                               size_t size, FmuState *reuse)
{
    size_t need = instance_serialized_size();
    char problem[MESSAGE_SIZE];
    const unsigned char *p;
    FmuState *s;
    int k, mode, fmi_version, interface;
    problem[0] = '\0';
    if (buffer == NULL)
        snprintf(problem, sizeof problem, "serializedState is NULL");
    else if (size != need)
        snprintf(problem, sizeof problem, "a serialized FMU state has %lu bytes, not %lu",
                 (unsigned long)need, (unsigned long)size);
    else if (memcmp(buffer, SERIAL_MAGIC, 8) != 0)
        snprintf(problem, sizeof problem, "not a serialized FMU state of this FMU (no magic)");
    else if (get_u32(buffer + 8) != SERIAL_VERSION)
        snprintf(problem, sizeof problem,
                 "serialized FMU state of format %lu, this FMU reads format %u",
                 get_u32(buffer + 8), SERIAL_VERSION);
    else if (get_u32(buffer + 12) != need || get_u32(buffer + 16) != fingerprint()
             || get_u32(buffer + 32) != MODEL_N_PARAMETERS
             || get_u32(buffer + 36) != MODEL_N_STATES || get_u32(buffer + 40) != MODEL_N_INPUTS)
        snprintf(problem, sizeof problem, "the serialized FMU state is of another model");
    else if (memchr(buffer + SERIAL_HEADER + 8u * SERIAL_DOUBLES, 0, REFUSAL_SIZE) == NULL)
        snprintf(problem, sizeof problem,
                 "the serialized FMU state's refusal message is not terminated");
    if (problem[0] == '\0') {
        fmi_version = (int)(get_u32(buffer + 20) & 0xffu);
        interface = (int)(get_u32(buffer + 24) & 0xffu);
        mode = get_u32(buffer + 28) >= MODE_COUNT ? -1 : (int)get_u32(buffer + 28);
        state_problem(inst, fmi_version, interface, mode, problem, sizeof problem);
    }
    if (problem[0] != '\0') {
        instance_log(inst, STATUS_ERROR, "%s refused: %s", call, problem);
        return NULL;
    }
    s = reuse != NULL && reuse->magic == FMU_STATE_MAGIC ? reuse : (FmuState *)malloc(sizeof *s);
    if (s == NULL) {
        instance_log(inst, STATUS_ERROR, "%s refused: out of memory", call);
        return NULL;
    }
    memset(s, 0, sizeof *s);
    s->magic = FMU_STATE_MAGIC;
    s->fmi_version = fmi_version;
    s->interface = interface;
    s->d.mode = mode;
    p = buffer + SERIAL_HEADER;
    for (k = 0; k < SERIAL_DOUBLES; ++k, p += 8)
        *serial_double(&s->d, k) = get_f64(p);
    copy_text(s->d.refusal, REFUSAL_SIZE, (const char *)p);
    return s;
}
