/*
 * The instance of the native edition, shared by its FMI 2.0 and FMI 3.0 functions.
 *
 * In the manner of the Modelica Reference-FMUs: the FMI state machine is written
 * once, here; the model (model.h: generated tables, physics and refusal rules) is
 * separate, and fmi2Functions.c / fmi3Functions.c only translate their version's
 * calls.  The state machine is that of the pythonfmu editions' adapters
 * (fmu_src/embedded/furuta_fmi/slave.py, lifecycle.py, fmi2.py, fmi3.py), with their messages;
 * a model's rules (its parameters' ranges, its initial values, its steps) and their
 * messages are generated from the model's Python into model.c.
 *
 * What an instance knows of its model is model.h: no name of a variable or
 * parameter, and no rule of a model, is written here.
 */
#ifndef FURUTA_NATIVE_INSTANCE_H
#define FURUTA_NATIVE_INSTANCE_H

#include <stddef.h>

#include "model.h"

/* The FMI status; fmi2Status and fmi3Status have these values in this order. */
typedef enum {
    STATUS_OK = 0,
    STATUS_WARNING = 1,
    STATUS_DISCARD = 2,
    STATUS_ERROR = 3,
    STATUS_FATAL = 4
} Status;

typedef enum { INTERFACE_CO_SIMULATION = 0, INTERFACE_MODEL_EXCHANGE = 1 } Interface;

/* Where an instance is in the FMI state machine.  The pythonfmu editions' lifecycle
   (lifecycle.py) is coarser: INSTANTIATED is MODE_INSTANTIATED and
   MODE_INITIALIZATION, STEPPING is MODE_STEP (Co-Simulation), MODE_EVENT and
   MODE_CONTINUOUS (Model Exchange). */
typedef enum {
    MODE_INSTANTIATED = 0,    /* instantiated, before enterInitializationMode */
    MODE_INITIALIZATION = 1,  /* initialization mode */
    MODE_STEP = 2,            /* Co-Simulation: Step Mode (slaveInitialized) */
    MODE_EVENT = 3,           /* Model Exchange: Event Mode */
    MODE_CONTINUOUS = 4,      /* Model Exchange: Continuous-Time Mode */
    MODE_REFUSED = 5,         /* initialization (or a restored FMU state) was refused:
                                 every step is refused with `refusal`, until reset */
    MODE_TERMINATED = 6
} Mode;

#define MODE_COUNT 7
/* Bit of a mode in an "allowed in" mask. */
#define IN(mode) (1u << (mode))
#define IN_ANY 0xffffffffu

/* Room for the refusal message of an instance (it is part of the FMU state). */
#define REFUSAL_SIZE 512
/* Room for one log message. */
#define MESSAGE_SIZE 1024

/* Everything an FMU state holds: plain data, copied by value. */
typedef struct {
    double parameters[MODEL_N_PARAMETERS];  /* values of the parameters (MODEL_PARAMETERS) */
    double initial[MODEL_N_STATES];         /* values of the initial-value parameters */
    double inputs[MODEL_N_INPUTS];
    double states[MODEL_N_STATES];          /* the outputs; continuous states in ME */
    double held[MODEL_N_STATES];            /* the state the computed outputs are of
                                               (MODEL_OUTPUTS_SAMPLED) */
    double time;                            /* the FMU's own time [s] */
    int mode;                               /* Mode */
    char refusal[REFUSAL_SIZE];             /* why steps are refused ("" if they are not) */
} InstanceData;

struct Instance;
/* How an FMI version hands a message to its host's logger. */
typedef void (*InstanceLogger)(struct Instance *inst, Status status, const char *category,
                               const char *message);

typedef struct Instance {
    InstanceData d;
    struct ModelParameters built;  /* the parameters as initialization checked them */
    int fmi_version;               /* 2 or 3 */
    Interface interface;
    char *name;                    /* instanceName (a copy) */
    InstanceLogger logger;         /* NULL: no logger */
    void *environment;             /* the host's componentEnvironment / instanceEnvironment */
    void (*callback)(void);        /* the version's logger function (for `logger`) */
    int logging_on;
    unsigned categories;           /* bit i: LOG_CATEGORIES[i] on */
    unsigned magic;                /* INSTANCE_MAGIC while alive */
} Instance;

#define INSTANCE_MAGIC 0x464e4931u   /* "FNI1" */

/* The log categories of the modelDescription, in this order. */
#define LOG_CATEGORY_COUNT 5
extern const char *const LOG_CATEGORIES[LOG_CATEGORY_COUNT];

/* A new instance with the start values (NULL if out of memory); name is copied. */
Instance *instance_new(int fmi_version, Interface interface, const char *name,
                       InstanceLogger logger, void (*callback)(void), void *environment,
                       int logging_on);
void instance_free(Instance *inst);
/* Back to the start values, MODE_INSTANTIATED, time 0 (fmi2Reset / fmi3Reset). */
void instance_reset(Instance *inst);

/* Log a message (printf format); errors, discards and warnings are always logged, the
   rest only with logging on and its category (logAll) enabled. */
void instance_log(Instance *inst, Status status, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* fmi2SetDebugLogging / fmi3SetDebugLogging. */
Status instance_set_debug_logging(Instance *inst, const char *call, int logging_on,
                                  size_t n_categories, const char *const categories[]);

/* The name of a mode in "... not allowed in <name>" messages. */
const char *mode_name(int mode);
/* The pythonfmu lifecycle's name of a mode ("instantiated", "stepping", ...). */
const char *lifecycle_name(int mode);
/* STATUS_OK if `call` may be made in the instance's mode (`allowed`: IN() bits), else
   an error message "<call> refused: not allowed in <mode>" and STATUS_ERROR. */
Status instance_allowed(Instance *inst, const char *call, unsigned allowed);
/* Refuse a call the FMU does not offer: an error message "<call> refused: <why>". */
Status instance_unsupported(Instance *inst, const char *call, const char *why);

/* The variable table of the instance's FMI version. */
const ModelVariable *instance_variables(const Instance *inst, size_t *count);

/* Get/set Float64 (fmi2GetReal, fmi3GetFloat64, ...) with the editions' checks:
   unknown value references, counts, NULL arrays, what may be set when.
   `call` is the FMI function's name, used in the messages. */
Status instance_get_real(Instance *inst, const char *call, const unsigned vr[], size_t nvr,
                         double values[], size_t nvalues);
Status instance_set_real(Instance *inst, const char *call, const unsigned vr[], size_t nvr,
                         const double values[], size_t nvalues);
/* Get/set Integer (fmi2GetInteger, fmi3GetInt32, ...) with the same checks. */
Status instance_get_integer(Instance *inst, const char *call, const unsigned vr[], size_t nvr,
                            int values[], size_t nvalues);
Status instance_set_integer(Instance *inst, const char *call, const unsigned vr[], size_t nvr,
                            const int values[], size_t nvalues);
/* An access of another type (FMI 2.0: Boolean, String): refused as the adapters refuse
   it (the unknown value references, else "valueReference 0 is m2, not a Boolean
   variable"; a set adds "; nothing set"). */
Status instance_check_other_type(Instance *inst, const char *call, const char *type,
                                 const unsigned vr[], size_t nvr, int setting);

/* The lifecycle. */
Status instance_enter_initialization(Instance *inst, const char *call, double start_time);
Status instance_exit_initialization(Instance *inst);
Status instance_terminate(Instance *inst, const char *call);
/* doStep: the editions' rules and the model's step; STATUS_ERROR when refused,
   STATUS_DISCARD when the step is discarded (state kept). */
Status instance_do_step(Instance *inst, double current_time, double step_size);

/* Model Exchange: dx/dt at the current state and inputs ("derivatives refused: ...",
   NaN and STATUS_ERROR when they cannot be computed). */
Status instance_derivatives(Instance *inst, double dx[MODEL_N_STATES]);
/* Check an array size of an ME call against MODEL_N_STATES ("<call> refused: 4 states,
   got 3 values"); NULL with n > 0 is refused too. */
Status instance_check_states(Instance *inst, const char *call, const void *array, size_t n,
                             size_t expected);

/* FMU state. */
typedef struct FmuState FmuState;
FmuState *instance_get_state(Instance *inst, FmuState *reuse);
Status instance_set_state(Instance *inst, const char *call, const FmuState *state);
Status instance_free_state(Instance *inst, const char *call, FmuState *state);
/* The fixed size of a serialized FMU state. */
size_t instance_serialized_size(void);
Status instance_serialize(Instance *inst, const char *call, const FmuState *state,
                          unsigned char *buffer, size_t size);
/* An FMU state from a buffer, in `reuse` if it is one (else a new one); NULL and an
   error message if the buffer is not a serialized state of this FMU's kind. */
FmuState *instance_deserialize(Instance *inst, const char *call, const unsigned char *buffer,
                               size_t size, FmuState *reuse);

#endif
