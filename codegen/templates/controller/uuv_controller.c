/* The uuv_casadi MPC controller runtime; see uuv_controller.h. A line-by-line port of
 * controller/mpc.py (`MpcController`): the same operations in the same order, so its
 * commands equal the Python controller's to rounding. */
#include "uuv_controller.h"

#include <math.h>
#include <string.h>

#define NU UUV_N_INPUTS
#define NX UUV_N_STATE

/* 1 if every value is finite and within +-UUV_INPUT_LIMIT (NaN fails the comparison). */
static int all_finite(const double* v, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        if (!(fabs(v[i]) <= UUV_INPUT_LIMIT)) return 0;
    }
    return 1;
}

static void fill(double* v, int n, double value) {
    int i;
    for (i = 0; i < n; ++i) v[i] = value;
}

#ifdef UUV_SINGLE_PRECISION
/* A single-precision build's conversions around the step (uuv_controller.h: `real`). */
static void to_real(casadi_real* out, const double* v, int n) {
    int i;
    for (i = 0; i < n; ++i) out[i] = (casadi_real)v[i];
}

static void from_real(double* out, const casadi_real* v, int n) {
    int i;
    for (i = 0; i < n; ++i) out[i] = (double)v[i];
}

/* The step's inputs in its type (n_ref horizon steps, `moves` moves), arg pointed at them. */
static void real_inputs(uuv_controller_state* s, int n_ref, int moves) {
    to_real(s->real.x, s->x, NX);
    to_real(s->real.x_last, s->x_last, NX);
    to_real(s->real.u_start, s->u_start_in, NU);
    to_real(s->real.u_end, s->u_end_in, NU);
    to_real(s->real.ref, s->ref, UUV_N_OUTPUTS * n_ref);
    to_real(s->real.depth_limit, s->depth_limit, n_ref);
    to_real(&s->real.psi_ms, &s->psi_ms, 1);
    to_real(s->real.du_guess, s->du_guess, NU * moves);
    to_real(s->real.d_prev, s->d_prev, NX);
    to_real(&s->real.d_gain, &s->d_gain, 1);
    to_real(s->real.current, s->current, 3);
    s->arg[UUV_STEP_IN_X] = s->real.x;
    s->arg[UUV_STEP_IN_X_PREV] = s->real.x_last;
    s->arg[UUV_STEP_IN_U_START] = s->real.u_start;
    s->arg[UUV_STEP_IN_U_END] = s->real.u_end;
    s->arg[UUV_STEP_IN_REF] = s->real.ref;
    s->arg[UUV_STEP_IN_DEPTH_LIMIT] = s->real.depth_limit;
    s->arg[UUV_STEP_IN_PSI_MS] = &s->real.psi_ms;
    s->arg[UUV_STEP_IN_DU_GUESS] = s->real.du_guess;
    s->arg[UUV_STEP_IN_D_PREV] = s->real.d_prev;
    s->arg[UUV_STEP_IN_D_GAIN] = &s->real.d_gain;
    s->arg[UUV_STEP_IN_CURRENT] = s->real.current;
    s->res[UUV_STEP_OUT_DU] = s->real.du;
    s->res[UUV_STEP_OUT_Y_PRED] = s->real.y_pred;
    s->res[UUV_STEP_OUT_SLACK] = s->real.slack;
    s->res[UUV_STEP_OUT_RESIDUAL] = &s->real.residual;
    s->res[UUV_STEP_OUT_D] = s->real.d_out;
}

/* The step's outputs back in double. */
static void real_outputs(uuv_controller_state* s, int n_ref, int moves, int n_slack) {
    from_real(s->du, s->real.du, NU * moves);
    from_real(s->y_pred, s->real.y_pred, UUV_N_OUTPUTS * n_ref);
    from_real(s->slack, s->real.slack, n_slack);
    from_real(&s->residual, &s->real.residual, 1);
    from_real(s->d_out, s->real.d_out, NX);
}
#endif

/* The MPC's state: the measured controller state, then the lag estimate. */
static void full_state(const uuv_controller_state* s, const double* measured, double* x) {
    memcpy(x, measured, sizeof(double) * UUV_N_MEASURED);
    if (s->config.with_lag) memcpy(x + UUV_N_MEASURED, s->lag_state, sizeof(double) * UUV_N_LAG);
}

/* Future moves (NU x cols, period dt_old) resampled onto dt_new (n_new moves). */
static void resample_moves(const double* moves, int cols, double dt_old, double dt_new,
                           int n_new, double* out) {
    double csum[NU * (UUV_MAX_MOVES + 1)];
    int i, j;
    if (cols <= 0) {
        fill(out, NU * n_new, 0.0);
        return;
    }
    for (i = 0; i < NU; ++i) {
        csum[i] = moves[i];
        for (j = 1; j < cols; ++j) csum[i + NU * j] = csum[i + NU * (j - 1)] + moves[i + NU * j];
    }
    for (j = 0; j < n_new; ++j) {
        int index = (int)floor((double)j * dt_new / dt_old + 1e-9);
        if (index > cols - 1) index = cols - 1;
        for (i = 0; i < NU; ++i) out[i + NU * j] = csum[i + NU * index];
    }
    for (j = n_new - 1; j > 0; --j) {
        for (i = 0; i < NU; ++i) out[i + NU * j] -= out[i + NU * (j - 1)];
    }
}

static void swap_phase(uuv_controller_state* s, int next, const double* measured) {
    const uuv_phase_config* old = &s->config.phases[s->phase];
    const uuv_phase_config* new_ = &s->config.phases[next];
    double ratio = new_->dt / old->dt;
    int i;
    if (s->has_x_prev) {
        double x[NX];
        full_state(s, measured, x);
        for (i = 0; i < NX; ++i) s->x_prev[i] = x[i] - (x[i] - s->x_prev[i]) * ratio;
    }
    for (i = 0; i < NU; ++i) {
        s->u_start[i] = new_->hold == UUV_ZOH ? s->u_end[i]
                                              : s->u_end[i] - (s->u_end[i] - s->u_start[i]) * ratio;
    }
    if (s->has_plan) {
        double rest[NU * (UUV_MAX_MOVES + 1)];
        int cols = s->plan_cols - 1 - s->plan_age;
        if (cols < 0) cols = 0;
        memcpy(rest, s->plan + NU * (1 + s->plan_age), sizeof(double) * NU * cols);
        fill(s->plan, NU, 0.0); /* slot 0: "already applied" */
        resample_moves(rest, cols, old->dt, new_->dt, new_->moves, s->plan + NU);
        s->plan_cols = 1 + new_->moves;
        s->plan_age = 0;
    }
    s->phase = next;
    s->pending_phase = -1;
    s->iw[UUV_STEP_IW_WARM] = 0; /* the new phase's QP starts cold */
    if (s->has_d) {
        for (i = 0; i < NX; ++i) s->d[i] = s->d[i] * ratio;
    }
}

/* The previous plan shifted by the moves already applied, zero-padded. */
static void warm_start(const uuv_controller_state* s, int moves, double* guess) {
    int k = 0;
    fill(guess, NU * moves, 0.0);
    if (s->has_plan) {
        k = s->plan_cols - 1 - s->plan_age;
        if (k > moves) k = moves;
        if (k > 0) memcpy(guess, s->plan + NU * (1 + s->plan_age), sizeof(double) * NU * k);
    }
}

/* Next move of the previous plan (zero once the plan is used up). */
static void fallback_move(uuv_controller_state* s, double* move) {
    fill(move, NU, 0.0);
    if (!s->has_plan) return;
    s->plan_age += 1;
    if (s->plan_age >= s->plan_cols) return;
    memcpy(move, s->plan + NU * s->plan_age, sizeof(double) * NU);
}

static void advance_lag(uuv_controller_state* s, const double* tau_start, const double* tau_end) {
    const uuv_phase_config* p = &s->config.phases[s->phase];
    int i;
    if (!s->config.with_lag) return;
    for (i = 0; i < NU; ++i) {
        double y = s->lag_state[i], y_dot = s->lag_state[NU + i];
        double next_y = p->lag_a[0] * y + p->lag_a[1] * y_dot;
        double next_y_dot = p->lag_a[2] * y + p->lag_a[3] * y_dot;
        next_y = next_y + p->lag_b0[0] * tau_start[i];
        next_y_dot = next_y_dot + p->lag_b0[1] * tau_start[i];
        s->lag_state[i] = next_y + p->lag_b1[0] * tau_end[i];
        s->lag_state[NU + i] = next_y_dot + p->lag_b1[1] * tau_end[i];
    }
}

/* Rule 3 of uuv_controller.h: scale tau back inside the thrust limits (with the residual
 * tolerance); 1 if it did. A NaN thruster force fails both comparisons: within. */
static int within_thrust_limits(const uuv_controller_config* c, double* tau) {
    double scale = 1.0;
    int over = 0, finite = 1, i, j;
    for (i = 0; i < UUV_N_THRUSTERS; ++i) {
        double thrust = 0.0, bound;
        for (j = 0; j < NU; ++j) thrust += c->allocation_pinv[i + UUV_N_THRUSTERS * j] * tau[j];
        if (thrust > c->thrust_upper[i] + c->residual_tolerance) {
            bound = c->thrust_upper[i];
        } else if (thrust < c->thrust_lower[i] - c->residual_tolerance) {
            bound = c->thrust_lower[i];
        } else {
            continue;
        }
        over = 1;
        if (!isfinite(thrust)) {
            finite = 0;
        } else if (bound / thrust < scale) {
            scale = bound / thrust;
        }
    }
    if (!over) return 0;
    for (j = 0; j < NU; ++j) tau[j] = finite ? tau[j] * scale : 0.0;
    return 1;
}

int uuv_controller_init(uuv_controller_state* s, const uuv_controller_config* c) {
    double gain;
    int i;
    if (!s || !c || c->initial_phase < 0 || c->initial_phase >= UUV_N_PHASES) {
        return UUV_BAD_ARGUMENT;
    }
    memset(s, 0, sizeof(*s));
    s->config = *c;
    s->phase = c->initial_phase;
    s->pending_phase = -1;
    gain = c->with_lag ? c->lag_dc_gain : 1.0;
    for (i = 0; i < NU; ++i) {
        s->u_start[i] = s->u_end[i] = c->tau0[i];
        s->lag_state[i] = c->tau0[i] * gain;
        s->lag_state[NU + i] = 0.0;
    }
    return UUV_OK;
}

int uuv_controller_set_phase(uuv_controller_state* s, int phase) {
    if (!s || phase < 0 || phase >= UUV_N_PHASES) return UUV_BAD_ARGUMENT;
    s->pending_phase = phase != s->phase ? phase : -1;
    return UUV_OK;
}

int uuv_controller_next_horizon(const uuv_controller_state* s) {
    return s->config.phases[s->pending_phase >= 0 ? s->pending_phase : s->phase].horizon;
}

int uuv_controller_reconfigure(uuv_controller_state* s, const double* pinv, const double* lower,
                               const double* upper) {
    int i;
    if (!s || !pinv || !lower || !upper) return UUV_BAD_ARGUMENT;
    if (!all_finite(pinv, UUV_N_THRUSTERS * NU) || !all_finite(lower, UUV_N_THRUSTERS) ||
        !all_finite(upper, UUV_N_THRUSTERS)) {
        return UUV_BAD_ARGUMENT;
    }
    for (i = 0; i < UUV_N_THRUSTERS; ++i) {
        if (!(lower[i] <= 0.0 && upper[i] >= 0.0)) return UUV_BAD_ARGUMENT;
    }
    for (i = 0; i < UUV_N_PHASES; ++i) { /* only a DAQP phase's step takes an allocation */
        if (!s->config.phases[i].allocate || !s->config.phases[i].warm_start) {
            return UUV_BAD_ARGUMENT;
        }
    }
    memcpy(s->config.allocation_pinv, pinv, sizeof(s->config.allocation_pinv));
    memcpy(s->config.thrust_lower, lower, sizeof(s->config.thrust_lower));
    memcpy(s->config.thrust_upper, upper, sizeof(s->config.thrust_upper));
    for (i = 0; i < UUV_N_PHASES; ++i) {
#ifdef UUV_SINGLE_PRECISION
        to_real(s->real.pinv, s->config.allocation_pinv, UUV_N_THRUSTERS * NU);
        to_real(s->real.lower, s->config.thrust_lower, UUV_N_THRUSTERS);
        to_real(s->real.upper, s->config.thrust_upper, UUV_N_THRUSTERS);
        s->config.phases[i].allocate(s->iw, s->w, s->real.pinv, s->real.lower, s->real.upper);
#else
        s->config.phases[i].allocate(s->iw, s->w, s->config.allocation_pinv,
                                     s->config.thrust_lower, s->config.thrust_upper);
#endif
    }
    s->iw[UUV_STEP_IW_WARM] = 0; /* the next QP starts cold */
    return UUV_OK;
}

int uuv_controller_step(uuv_controller_state* s, const uuv_measurement* m,
                        const uuv_reference* r, uuv_command* cmd) {
    const uuv_phase_config* spec;
    double move[NU], u_new[NU], tau_start[NU];
    int status = UUV_OK, solved = 0, bad_lag = 0, ok, i, n_ref, iterations = -1;
    if (!s || !m || !cmd) {
        if (cmd) memset(cmd, 0, sizeof(*cmd));
        return UUV_BAD_ARGUMENT;
    }
    if (m->has_lag && s->config.with_lag) { /* a non-finite lag never enters the estimate */
        bad_lag = !all_finite(m->lag, UUV_N_LAG);
        if (!bad_lag) memcpy(s->lag_state, m->lag, sizeof(s->lag_state));
    }
    if (s->pending_phase >= 0) swap_phase(s, s->pending_phase, m->state);
    spec = &s->config.phases[s->phase];
    full_state(s, m->state, s->x);
    memcpy(s->x_last, s->has_x_prev ? s->x_prev : s->x, sizeof(s->x_last));
    memcpy(s->u_start_in, s->u_start, sizeof(s->u_start_in));
    memcpy(s->u_end_in, s->u_end, sizeof(s->u_end_in));
    n_ref = spec->horizon;
    if (!r || r->horizon != spec->horizon) {
        status |= UUV_BAD_ARGUMENT | UUV_REJECTED;
        fill(s->ref, UUV_N_OUTPUTS * n_ref, NAN);
        fill(s->depth_limit, n_ref, NAN);
        s->psi_ms = NAN;
    } else {
        memcpy(s->ref, r->pose, sizeof(double) * UUV_N_OUTPUTS * n_ref);
        memcpy(s->depth_limit, r->depth_limit, sizeof(double) * n_ref);
        s->psi_ms = r->psi_ms;
    }
    warm_start(s, spec->moves, s->du_guess);
    if (s->has_d) {
        memcpy(s->d_prev, s->d, sizeof(s->d_prev));
    } else {
        fill(s->d_prev, NX, 0.0);
    }
    s->d_gain = s->has_d ? spec->disturbance_gain : 1.0;
    if (m->has_current) {
        memcpy(s->current, m->current, sizeof(s->current));
    } else {
        fill(s->current, 3, 0.0);
    }

    fill(s->du, NU * spec->moves, NAN);
    fill(s->y_pred, UUV_N_OUTPUTS * n_ref, NAN);
    fill(s->slack, spec->n_slack, NAN);
    fill(s->d_out, NX, NAN);
    s->residual = NAN;
    if (bad_lag || !all_finite(s->x, NX) || !all_finite(s->x_last, NX) || !all_finite(s->u_start_in, NU) ||
        !all_finite(s->u_end_in, NU) || !all_finite(s->ref, UUV_N_OUTPUTS * n_ref) ||
        !all_finite(s->depth_limit, n_ref) || !all_finite(&s->psi_ms, 1) ||
        !all_finite(s->du_guess, NU * spec->moves) || !all_finite(s->d_prev, NX) ||
        !all_finite(&s->d_gain, 1) || !all_finite(s->current, 3)) {
        s->rejected += 1;
        status |= UUV_REJECTED;
    } else {
#ifdef UUV_SINGLE_PRECISION
        real_inputs(s, n_ref, spec->moves);
        solved = spec->step(s->arg, s->res, s->iw, s->w, 0) == 0;
        real_outputs(s, n_ref, spec->moves, spec->n_slack);
#else
        s->arg[UUV_STEP_IN_X] = s->x;
        s->arg[UUV_STEP_IN_X_PREV] = s->x_last;
        s->arg[UUV_STEP_IN_U_START] = s->u_start_in;
        s->arg[UUV_STEP_IN_U_END] = s->u_end_in;
        s->arg[UUV_STEP_IN_REF] = s->ref;
        s->arg[UUV_STEP_IN_DEPTH_LIMIT] = s->depth_limit;
        s->arg[UUV_STEP_IN_PSI_MS] = &s->psi_ms;
        s->arg[UUV_STEP_IN_DU_GUESS] = s->du_guess;
        s->arg[UUV_STEP_IN_D_PREV] = s->d_prev;
        s->arg[UUV_STEP_IN_D_GAIN] = &s->d_gain;
        s->arg[UUV_STEP_IN_CURRENT] = s->current;
        s->res[UUV_STEP_OUT_DU] = s->du;
        s->res[UUV_STEP_OUT_Y_PRED] = s->y_pred;
        s->res[UUV_STEP_OUT_SLACK] = s->slack;
        s->res[UUV_STEP_OUT_RESIDUAL] = &s->residual;
        s->res[UUV_STEP_OUT_D] = s->d_out;
        solved = spec->step(s->arg, s->res, s->iw, s->w, 0) == 0;
#endif
        if (spec->warm_start) iterations = (int)s->iw[UUV_STEP_IW_ITERATIONS];
        if (!solved) {
            fill(s->du, NU * spec->moves, NAN);
            fill(s->slack, spec->n_slack, NAN);
            s->residual = NAN;
        }
    }
    ok = solved && all_finite(s->du, NU * spec->moves) && isfinite(s->residual) &&
         s->residual <= s->config.residual_tolerance;
    if (ok) {
        memcpy(s->plan, s->du, sizeof(double) * NU * spec->moves);
        s->plan_cols = spec->moves;
        s->plan_age = 0;
        s->has_plan = 1;
        memcpy(s->d, s->d_out, sizeof(s->d));
        s->has_d = 1;
        memcpy(move, s->du, sizeof(move));
        s->consecutive_failures = 0;
    } else {
        s->failures += 1;
        s->consecutive_failures += 1;
        if (spec->warm_start) s->iw[UUV_STEP_IW_WARM] = 0; /* no working set to start from */
        status |= UUV_FALLBACK;
        fallback_move(s, move);
        fill(s->y_pred, UUV_N_OUTPUTS * n_ref, NAN);
    }
    for (i = 0; i < NU; ++i) u_new[i] = s->u_end[i] + move[i];
    if (s->config.max_consecutive_failures > 0 &&
        s->consecutive_failures >= s->config.max_consecutive_failures) {
        fill(u_new, NU, 0.0);
        status |= UUV_SAFE_ZERO;
    }
    if (within_thrust_limits(&s->config, u_new)) status |= UUV_CLAMPED;
    for (i = 0; i < NU; ++i) tau_start[i] = spec->hold == UUV_FOH ? s->u_end[i] : u_new[i];
    advance_lag(s, tau_start, u_new);
    memcpy(s->x_prev, s->x, sizeof(s->x_prev));
    s->has_x_prev = 1;
    memcpy(s->u_start, tau_start, sizeof(tau_start));
    memcpy(s->u_end, u_new, sizeof(u_new));

    memcpy(cmd->tau_start, tau_start, sizeof(tau_start));
    memcpy(cmd->tau_end, u_new, sizeof(u_new));
    cmd->dt = spec->dt;
    cmd->hold = spec->hold;
    cmd->phase = s->phase;
    cmd->ok = ok;
    cmd->residual = s->residual;
    cmd->qp_iterations = iterations;
    cmd->n_slack = spec->n_slack;
    memcpy(cmd->slack, s->slack, sizeof(double) * spec->n_slack);
    cmd->horizon = n_ref;
    memcpy(cmd->y_pred, s->y_pred, sizeof(double) * UUV_N_OUTPUTS * n_ref);
    return status;
}
