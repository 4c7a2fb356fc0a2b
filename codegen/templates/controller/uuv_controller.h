/* The uuv_casadi MPC controller runtime: everything `MpcController` (controller/mpc.py)
 * does around the generated per-phase QP steps, in C99, with no malloc and no globals.
 *
 * One caller-owned `uuv_controller_state` holds all memory (the steps' work arrays too).
 * Per control period the caller passes the measured state and the reference over the
 * phase's horizon; `uuv_controller_step` returns the command for the next period and a
 * status. Bad input never becomes thrust: a non-finite measurement or reference (or one
 * beyond +-UUV_INPUT_LIMIT) is not solved, a failed or non-finite solve is not applied,
 * and the command is then the previous plan's next move (zero force after
 * `max_consecutive_failures`, if set); a command beyond the thrust limits is scaled back
 * inside them.
 *
 * Units: SI (N, N m, m, rad, s); arrays column-major like the step functions'.
 */
#ifndef UUV_CONTROLLER_H
#define UUV_CONTROLLER_H

#include "uuv_controller_config.h" /* sizes and the phases' steps (generated) */

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { UUV_ZOH = 0, UUV_FOH = 1 } uuv_hold;

/* UUV_INPUT_LIMIT (uuv_controller_config.h, rendered from Python's INPUT_LIMIT, one rule
 * for every controller): an input beyond this magnitude is refused like a NaN (no
 * measurement or reference is). */

/* Status of one step (bit flags; 0 = the new solution is applied). */
enum {
    UUV_OK = 0,
    UUV_FALLBACK = 1,      /* the solve failed: the previous plan's next move is applied */
    UUV_REJECTED = 2,      /* a non-finite measurement or reference: not solved */
    UUV_SAFE_ZERO = 4,     /* too many failures in a row: zero force */
    UUV_CLAMPED = 8,       /* the command exceeded the thrust limits and was scaled back */
    UUV_BAD_ARGUMENT = 16  /* null pointer or a reference of the wrong horizon: zero force */
};

typedef int (*uuv_step_function)(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                                 casadi_real* w, int mem);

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
} uuv_phase_config;

typedef struct {
    uuv_phase_config phases[UUV_N_PHASES];
    int initial_phase;
    int with_lag;                  /* the state carries the thrusters' lag [tau; tau_dot] */
    double lag_dc_gain;
    double tau0[UUV_N_INPUTS];     /* generalised forces held at start [N, N m] */
    double residual_tolerance;     /* a solution violating its constraints by more fails */
    int max_consecutive_failures;  /* zero force after this many failures in a row; 0: never */
    double max_thrust;             /* per thruster [N] */
    double allocation_pinv[UUV_N_THRUSTERS * UUV_N_INPUTS]; /* thrusts = pinv tau (col-major) */
} uuv_controller_config;

typedef struct {
    double state[UUV_N_MEASURED];  /* [u, v, w, q, r, x, y, z, theta, psi] */
    int has_lag;                   /* rpm feedback: the lag states are measured */
    double lag[UUV_N_LAG];         /* [tau (5); tau_dot (5)] */
    int has_current;
    double current[3];             /* estimated NED current [m/s] */
} uuv_measurement;

typedef struct {
    int horizon;                          /* must equal the phase's Np */
    double pose[UUV_N_OUTPUTS * UUV_MAX_HORIZON]; /* targets 5 x Np at t + dt .. t + Np dt */
    double depth_limit[UUV_MAX_HORIZON];  /* largest allowed depth [m] */
    double psi_ms;                        /* mother ship heading [rad] */
} uuv_reference;

typedef struct {
    double tau_start[UUV_N_INPUTS];  /* ZOH holds tau_start; FOH ramps start -> end */
    double tau_end[UUV_N_INPUTS];
    double dt;
    uuv_hold hold;
    int phase;
    int ok;                          /* the new solution was applied */
    double residual;
    int n_slack;
    double slack[UUV_MAX_SLACK];
    int horizon;
    double y_pred[UUV_N_OUTPUTS * UUV_MAX_HORIZON]; /* NaN when not ok */
} uuv_command;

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

/* One control period; returns the status flags above. */
int uuv_controller_step(uuv_controller_state* state, const uuv_measurement* measurement,
                        const uuv_reference* reference, uuv_command* command);

#ifdef __cplusplus
}
#endif
#endif /* UUV_CONTROLLER_H */
