/*
 * What a model gives the C FMI framework of the native edition.
 *
 * The framework (fmi2Functions.c, fmi3Functions.c and the shared instance.c)
 * is written once and knows no model.  A model is two generated files, written
 * at build time by fmu_src.packaging.native from the model's Python:
 *
 *   model_config.h  the sizes and constants (MODEL_IDENTIFIER, MODEL_N_*, the
 *                   substep rule, the time tolerance) and `struct ModelParameters`;
 *   model.c         the tables below, the physics (translated from furuta_model) and
 *                   the refusal rules with their messages (asked of the model's Python).
 *
 * Value references are positions in MODEL_FMI2_VARIABLES / MODEL_FMI3_VARIABLES,
 * as in the model's variable table (furuta_fmi.variables).
 */

#ifndef FURUTA_NATIVE_MODEL_H
#define FURUTA_NATIVE_MODEL_H

#include <stddef.h>

#include "model_config.h"

/* What a variable is, for the framework: where its value lives in an instance. */
typedef enum {
    VAR_TIME,        /* FMI 3.0's independent variable `time` (index -1) */
    VAR_PARAMETER,   /* a parameter: index into MODEL_PARAMETERS */
    VAR_START,       /* an initial-value parameter (theta1_0): index of the state it sets */
    VAR_INPUT,       /* an input: index into MODEL_INPUTS */
    VAR_STATE,       /* an output that is a continuous state: index into MODEL_STATES */
    VAR_DERIVATIVE,  /* a state derivative der(x) (Model Exchange): index of the state */
    VAR_OUTPUT       /* an output computed from state, inputs and parameters (tau_applied):
                        index for model_outputs */
} VariableKind;

typedef struct {
    const char *name;   /* the FMI name */
    VariableKind kind;
    int index;
    int integer;        /* an Integer (FMI 3.0: Int32) variable, else a Real (Float64) */
} ModelVariable;

/* The valid values of a parameter and the refusals of the others, as data: the
   generator takes the rule and the messages from the model's Python (the messages
   are printf formats of one %s, the value as Python's repr writes it). */
typedef struct {
    double minimum;      /* lower bound (-INFINITY: none) */
    int inclusive;       /* the bound itself is valid (>=) or not (>) */
    double maximum;      /* upper bound, inclusive (INFINITY: none) */
    int allow_inf;       /* +inf is valid (an absent limit) */
    int nonzero;         /* 0 is not valid */
    const char *finite_message;  /* the refusal of a value that is not finite, checked
                                    first (NULL: none, inf may be valid) */
    const char *range_message;   /* the refusal of a value outside the range */
} ParameterRange;

typedef struct {
    const char *name;
    const char *unit;
    const char *description;
    double start;              /* the default */
    int integer;               /* an Integer parameter: messages write it as an integer */
    ParameterRange range;
} ModelParameter;

typedef struct {
    const char *name;
    const char *unit;
    double start;              /* start value (inputs), or of the initial-value parameter (states) */
} ModelQuantity;

extern const ModelParameter MODEL_PARAMETERS[MODEL_N_PARAMETERS];
extern const ModelQuantity MODEL_STATES[MODEL_N_STATES];
extern const ModelQuantity MODEL_INPUTS[MODEL_N_INPUTS];
extern const ModelVariable MODEL_FMI2_VARIABLES[MODEL_FMI2_N_VARIABLES];
extern const ModelVariable MODEL_FMI3_VARIABLES[MODEL_FMI3_N_VARIABLES];

/* The named parameters (struct ModelParameters, model_config.h) from their values in
   MODEL_PARAMETERS order.  No check: the framework checks the ranges first. */
void model_parameters(const double values[MODEL_N_PARAMETERS], struct ModelParameters *p);

/* dx/dt at the state x for the inputs u (furuta_model.dynamics). */
void model_derivatives(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],
                       const struct ModelParameters *p, double dx[MODEL_N_STATES]);

/* The state after one communication step `step` [s] with u held (furuta_model.advance):
   model_substep_count(step) equal RK4 substeps.  The step must be finite and > 0. */
void model_advance(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],
                   const struct ModelParameters *p, double step, double out[MODEL_N_STATES]);

/* Every computed output (VAR_OUTPUT, MODEL_N_OUTPUTS of them, by index) at the state x
   and inputs u, at once: a model computes them together (the controller's law). */
void model_outputs(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],
                   const struct ModelParameters *p, double out[MODEL_N_OUTPUTS]);

/* Number of internal substeps of a communication step (furuta_model.substep_count);
   -1 if the step is not finite and > 0 (a model without substeps: 1). */
long long model_substep_count(double step);

/* Why there are no computed outputs at the state x and inputs u: 0 if there are,
   else nonzero and the message (a warning of the getter, Python's wording) in buf. */
int model_output_problem(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],
                         const struct ModelParameters *p, char *buf, size_t size);

/* The model's refusals, generated from its Python with the Python's messages (the
   message in buf, Python's wording and repr of the numbers; "" where there is none).
   The framework calls them; it knows no rule of a model. */

/* Why the parameters (MODEL_PARAMETERS order) and the initial values cannot start the
   model: the first parameter out of its range, then the initial values' rules. */
void model_setup_problem(const double values[MODEL_N_PARAMETERS],
                         const double initial[MODEL_N_STATES], char *buf, size_t size);
/* Why doStep(current_time, step) cannot be taken at the FMU's time own_time, with the
   parameters' values and the inputs u. */
void model_step_problem(double current_time, double step, double own_time,
                        const double values[MODEL_N_PARAMETERS],
                        const double u[MODEL_N_INPUTS], char *buf, size_t size);
/* Why the derivatives cannot be computed at the inputs u (Model Exchange). */
void model_derivative_problem(const double u[MODEL_N_INPUTS], char *buf, size_t size);
/* Why the step from current_time to the new state x is discarded (the state kept). */
void model_discard_problem(double current_time, const double x[MODEL_N_STATES],
                           const double u[MODEL_N_INPUTS], char *buf, size_t size);

/* What model_config.h says of the model's semantics (each 0 or 1 unless noted):
     MODEL_N_OUTPUTS               the number of computed outputs (model_outputs)
     MODEL_MODEL_EXCHANGE          the FMU offers Model Exchange (else Co-Simulation only)
     MODEL_STEP_NEEDS_OUTPUTS      a step needs the computed outputs (else refused with
                                   MODEL_NO_OUTPUT_REFUSAL, after the getter's warning)
     MODEL_OUTPUTS_BEFORE_START    computed outputs exist before initialization ends (from
                                   the values set so far); else they are NaN until then
     MODEL_OUTPUTS_SAMPLED         computed outputs are those of the state at the last
                                   input change or step start (a sampled-data model)
     MODEL_HAS_INTEGERS            the model has Integer (Int32) parameters */

#endif
