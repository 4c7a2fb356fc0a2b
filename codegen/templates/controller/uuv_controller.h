/* The uuv_casadi MPC controller runtime: everything `MpcController` (controller/mpc.py)
 * does around the generated per-phase QP steps, in C99, with no malloc and no globals.
 *
 * One caller-owned `uuv_controller_state` holds all memory (the steps' work arrays too).
 * Per control period the caller passes the measured state and the reference over the
 * phase's horizon; `uuv_controller_step` returns the command for the next period and a
 * status. Bad input never becomes thrust: a non-finite measurement or reference (or one
 * beyond +-UUV_INPUT_LIMIT) is not solved.
 *
 * The command rule, applied in this order every step (`MpcController`'s docstring states
 * it in the same words; the Python controller applies it at the same point of its step):
 * 1. A step whose solve fails (its inputs refused, the solver failed, or an answer that is
 *    not finite or whose constraint residual exceeds `residual_tolerance`) applies the
 *    previous plan's next move (zero once the plan is used up) and counts as a failure
 *    (UUV_FALLBACK); a successful solve resets the run of consecutive failures.
 * 2. After `max_consecutive_failures` failures in a row (0: never, the default of both)
 *    the command is zero force, every step until a solve succeeds (UUV_SAFE_ZERO).
 * 3. A command with a thruster force (pinv tau) beyond its limit by more than
 *    `residual_tolerance` is scaled back by the largest factor that brings every such
 *    force to its limit, or zeroed if one of them is not finite (UUV_CLAMPED).
 * The command is then held (ZOH) or ramped from the previous one (FOH), and the lag
 * estimate advanced with it.
 *
 * The measurement, reference and command structs, the hold codes and the status flags
 * are generated (uuv_controller_types.h, from uuv_casadi/codegen/abi.py, which also lays
 * out the SIL frames from the same fields).
 *
 * Units: SI (N, N m, m, rad, s); arrays column-major like the step functions'.
 */
#ifndef UUV_CONTROLLER_H
#define UUV_CONTROLLER_H

#include "uuv_controller_config.h" /* sizes and the phases' steps (generated) */
#include "uuv_controller_types.h"  /* uuv_hold, the status flags, the public structs */

#ifdef __cplusplus
extern "C" {
#endif

/* UUV_INPUT_LIMIT (uuv_controller_config.h, rendered from Python's INPUT_LIMIT, one rule
 * for every controller): an input beyond this magnitude is refused like a NaN (no
 * measurement or reference is). */

typedef int (*uuv_step_function)(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                                 casadi_real* w, int mem);
/* A step's re-allocation (<symbol>_allocate in its header): 0, or 1 if it takes none. */
typedef int (*uuv_allocate_function)(casadi_int* iw, casadi_real* w, const casadi_real* pinv,
                                     const casadi_real* lower, const casadi_real* upper);

typedef struct {
    const char* name;
    double dt;                 /* control period [s] */
    uuv_hold hold;
    int horizon;               /* Np */
    int moves;                 /* Nc */
    int n_slack;               /* soft constraint families */
    double disturbance_gain;   /* low-pass gain on the one-step residual d, (0, 1] */
    double lag_a[4];           /* one lag channel [tau, tau_dot]: x+ = A x + b0 u0 + b1 u1 */
    double lag_b0[2];          /* (A row-major) */
    double lag_b1[2];
    uuv_step_function step;
    int warm_start;            /* the step keeps DAQP's working set in iw (UUV_STEP_IW_*) */
    uuv_allocate_function allocate; /* writes a new allocation into the work arrays */
} uuv_phase_config;

typedef struct {
    uuv_phase_config phases[UUV_N_PHASES];
    int initial_phase;
    int with_lag;                  /* the state carries the thrusters' lag [tau; tau_dot] */
    double lag_dc_gain;
    double tau0[UUV_N_INPUTS];     /* generalised forces held at start [N, N m] */
    double residual_tolerance;     /* a solution violating its constraints by more fails */
    int max_consecutive_failures;  /* zero force after this many failures in a row; 0: never */
    double thrust_lower[UUV_N_THRUSTERS]; /* per thruster [N], <= 0 */
    double thrust_upper[UUV_N_THRUSTERS]; /* per thruster [N], >= 0 */
    double allocation_pinv[UUV_N_THRUSTERS * UUV_N_INPUTS]; /* thrusts = pinv tau (col-major) */
} uuv_controller_config;

typedef struct {
    uuv_controller_config config;
    int phase;
    int pending_phase;                 /* -1: none */
    double u_start[UUV_N_INPUTS], u_end[UUV_N_INPUTS];
    double lag_state[UUV_N_LAG];
    int has_x_prev;
    double x_prev[UUV_N_STATE];
    int has_plan, plan_cols, plan_age;
    double plan[UUV_N_INPUTS * (UUV_MAX_MOVES + 1)];
    int has_d;
    double d[UUV_N_STATE];
    long failures, rejected;
    int consecutive_failures;
    /* the step's inputs and outputs, then its work arrays */
    double x[UUV_N_STATE], x_last[UUV_N_STATE], u_start_in[UUV_N_INPUTS];
    double u_end_in[UUV_N_INPUTS];
    double ref[UUV_N_OUTPUTS * UUV_MAX_HORIZON], depth_limit[UUV_MAX_HORIZON], psi_ms;
    double du_guess[UUV_N_INPUTS * UUV_MAX_MOVES], d_prev[UUV_N_STATE], d_gain, current[3];
    double du[UUV_N_INPUTS * UUV_MAX_MOVES], y_pred[UUV_N_OUTPUTS * UUV_MAX_HORIZON];
    double slack[UUV_MAX_SLACK], residual, d_out[UUV_N_STATE];
#ifdef UUV_SINGLE_PRECISION
    /* A single-precision build (casadi_real float: `-DUUV_SINGLE_PRECISION
     * -Dcasadi_real=float`): the step's inputs and outputs in its own type, converted from
     * and to the double values above around each call; the runtime itself stays double. */
    struct {
        casadi_real x[UUV_N_STATE], x_last[UUV_N_STATE], u_start[UUV_N_INPUTS];
        casadi_real u_end[UUV_N_INPUTS], ref[UUV_N_OUTPUTS * UUV_MAX_HORIZON];
        casadi_real depth_limit[UUV_MAX_HORIZON], psi_ms, du_guess[UUV_N_INPUTS * UUV_MAX_MOVES];
        casadi_real d_prev[UUV_N_STATE], d_gain, current[3];
        casadi_real du[UUV_N_INPUTS * UUV_MAX_MOVES], y_pred[UUV_N_OUTPUTS * UUV_MAX_HORIZON];
        casadi_real slack[UUV_MAX_SLACK], residual, d_out[UUV_N_STATE];
        casadi_real pinv[UUV_N_THRUSTERS * UUV_N_INPUTS], lower[UUV_N_THRUSTERS];
        casadi_real upper[UUV_N_THRUSTERS];
    } real;
#endif
    const casadi_real* arg[UUV_SZ_ARG];
    casadi_real* res[UUV_SZ_RES];
    casadi_int iw[UUV_SZ_IW];
    casadi_real w[UUV_SZ_W];
} uuv_controller_state;

/* The exported scenario's configuration (generated: uuv_controller_config.c). */
void uuv_controller_default_config(uuv_controller_config* config);

/* 0, or UUV_BAD_ARGUMENT for a null pointer or an unknown initial phase. */
int uuv_controller_init(uuv_controller_state* state, const uuv_controller_config* config);

/* Swap to `phase` at the next step (cancels a pending swap if already there). */
int uuv_controller_set_phase(uuv_controller_state* state, int phase);

/* The horizon the next step expects (the pending phase's after a set_phase). */
int uuv_controller_next_horizon(const uuv_controller_state* state);

/* Re-allocate (a thruster failed or was derated): from the next step on, the QP's thrust
 * rows, post's residual and rule 3 hold thrusts = pinv tau within [lower, upper] [N]
 * (pinv UUV_N_THRUSTERS x UUV_N_INPUTS, column-major like config.allocation_pinv; a failed
 * unit: its row zero, lower = upper = 0). The values are copied into the state's config
 * and, through each phase's `allocate`, into the steps' work array (the allocation is a
 * runtime parameter of the generated QP, not a constant of its code: docs/c-runtime.md);
 * the next QP starts cold. The cost's weights stay the nominal ones. UUV_OK, or
 * UUV_BAD_ARGUMENT (nothing changed) for a null pointer, a value not finite or beyond
 * +-UUV_INPUT_LIMIT, a limit pair not lower <= 0 <= upper, or a phase whose step takes no
 * runtime allocation (qrqp). */
int uuv_controller_reconfigure(uuv_controller_state* state, const double* pinv,
                               const double* lower, const double* upper);

/* One control period; returns the status flags above. */
int uuv_controller_step(uuv_controller_state* state, const uuv_measurement* measurement,
                        const uuv_reference* reference, uuv_command* command);

#ifdef __cplusplus
}
#endif
#endif /* UUV_CONTROLLER_H */
