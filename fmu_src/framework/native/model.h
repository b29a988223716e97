/*
 * What a model gives the C FMI framework of the native edition.
 *
 * The framework (fmi2Functions.c, fmi3Functions.c and the shared instance.c)
 * is written once and knows no model.  A model is two generated files, written
 * at build time by fmu_src.packaging.native from the model's Python:
 *
 *   model_config.h  the sizes and constants (MODEL_IDENTIFIER, MODEL_N_*, the
 *                   substep rule, the time tolerance) and `struct ModelParameters`;
 *   model.c         the tables below and the physics (translated from furuta_model).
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
                        index for model_output */
} VariableKind;

typedef struct {
    const char *name;   /* the FMI name */
    VariableKind kind;
    int index;
} ModelVariable;

/* The valid range of a parameter: furuta_model.Range, as data. */
typedef struct {
    double minimum;      /* lower bound */
    int inclusive;       /* the bound itself is valid (>=) or not (>) */
    int allow_inf;       /* +inf is valid (an absent limit) */
    const char *text;    /* the rule as the refusal message states it ("> 0") */
} ParameterRange;

typedef struct {
    const char *name;
    const char *unit;
    const char *description;   /* the field's meaning, as in the refusal messages */
    double start;              /* the default */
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

/* The computed output `index` (VAR_OUTPUT) at the state x and inputs u. */
double model_output(int index, const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],
                    const struct ModelParameters *p);

/* Number of internal substeps of a communication step (furuta_model.substep_count);
   -1 if the step is not finite and > 0. */
long long model_substep_count(double step);

#endif
