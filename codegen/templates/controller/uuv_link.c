/* The SIL protocol's frame loop (uuv_link.h): parsing, the runtime's step, the replies. */
#include "uuv_link.h"

#include <stdint.h>
#include <string.h>

#define MAGIC_REQUEST 0x51565555u  /* "UUVQ" */
#define MAGIC_RESPONSE 0x52565555u /* "UUVR" */
enum { KIND_HELLO = 1, KIND_STEP = 2, KIND_SHUTDOWN = 3, KIND_ECHO = 4, KIND_RECONFIGURE = 5 };
#define HEADER_BYTES 16
#define FRAME_VALUES (SIL_REQ_VALUES > SIL_RES_VALUES ? SIL_REQ_VALUES : SIL_RES_VALUES)

static uint32_t get_u32(const unsigned char* p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void put_u32(unsigned char* p, uint32_t v) {
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16);
    p[3] = (unsigned char)(v >> 24);
}

static void reply(const uuv_link* link, uint16_t kind, uint32_t seq, int32_t status,
                  const double* values, size_t count) {
    unsigned char header[HEADER_BYTES];
    put_u32(header, MAGIC_RESPONSE);
    header[4] = SIL_VERSION & 0xff;
    header[5] = SIL_VERSION >> 8;
    header[6] = (unsigned char)(kind & 0xff);
    header[7] = (unsigned char)(kind >> 8);
    put_u32(header + 8, seq);
    put_u32(header + 12, (uint32_t)status);
    link->write(link->context, header, HEADER_BYTES);
    link->write(link->context, values, sizeof(double) * count);
    link->flush(link->context);
}

static void hello(const uuv_link* link, const uuv_controller_state* state, double* out) {
    int p;
    out[SIL_HELLO_VERSION] = SIL_VERSION;
    out[SIL_HELLO_MAX_HORIZON] = UUV_MAX_HORIZON;
    out[SIL_HELLO_MAX_SLACK] = UUV_MAX_SLACK;
    out[SIL_HELLO_N_MEASURED] = UUV_N_MEASURED;
    out[SIL_HELLO_N_INPUTS] = UUV_N_INPUTS;
    out[SIL_HELLO_N_OUTPUTS] = UUV_N_OUTPUTS;
    out[SIL_HELLO_N_PHASES] = UUV_N_PHASES;
    out[SIL_HELLO_INITIAL_PHASE] = state->config.initial_phase;
    out[SIL_HELLO_STATE_BYTES] = (double)sizeof(*state);
    out[SIL_HELLO_STACK_BYTES] = link->stack_bytes(link->context);
    for (p = 0; p < UUV_N_PHASES; ++p) {
        const uuv_phase_config* c = &state->config.phases[p];
        double* row = out + SIL_HELLO_PHASES + SIL_PHASE_VALUES * p;
        row[SIL_PHASE_DT] = c->dt;
        row[SIL_PHASE_HOLD] = c->hold;
        row[SIL_PHASE_HORIZON] = c->horizon;
        row[SIL_PHASE_MOVES] = c->moves;
        row[SIL_PHASE_N_SLACK] = c->n_slack;
    }
}

/* A STEP or ECHO request's values as the runtime's measurement and reference; the phase
 * to fly from arg (bits 8-15). */
static int parse(uint32_t arg, const double* in, uuv_measurement* m, uuv_reference* r) {
    double horizon = in[SIL_REQ_HORIZON];
    m->has_lag = (arg & 1u) != 0;
    m->has_current = (arg & 2u) != 0;
    r->horizon = horizon >= 1 && horizon <= UUV_MAX_HORIZON ? (int)horizon : -1; /* refused */
    memcpy(m->state, in + SIL_REQ_STATE, sizeof(m->state));
    memcpy(m->lag, in + SIL_REQ_LAG, sizeof(m->lag));
    memcpy(m->current, in + SIL_REQ_CURRENT, sizeof(m->current));
    r->psi_ms = in[SIL_REQ_PSI_MS];
    memcpy(r->pose, in + SIL_REQ_POSE, sizeof(r->pose));
    memcpy(r->depth_limit, in + SIL_REQ_DEPTH_LIMIT, sizeof(r->depth_limit));
    return (int)((arg >> 8) & 0xff);
}

/* ECHO: the request as parsed, written back in the request's layout (status: the flags
 * and phase as parsed), so a test can check every field's offset on both sides. */
static int32_t echo(uint32_t arg, const double* in, double* out) {
    static uuv_measurement m;
    static uuv_reference r;
    int phase = parse(arg, in, &m, &r);
    memset(out, 0, sizeof(double) * SIL_REQ_VALUES);
    out[SIL_REQ_HORIZON] = r.horizon;
    memcpy(out + SIL_REQ_STATE, m.state, sizeof(m.state));
    memcpy(out + SIL_REQ_LAG, m.lag, sizeof(m.lag));
    memcpy(out + SIL_REQ_CURRENT, m.current, sizeof(m.current));
    out[SIL_REQ_PSI_MS] = r.psi_ms;
    memcpy(out + SIL_REQ_POSE, r.pose, sizeof(r.pose));
    memcpy(out + SIL_REQ_DEPTH_LIMIT, r.depth_limit, sizeof(r.depth_limit));
    return (int32_t)(m.has_lag | (m.has_current << 1) | (phase << 8));
}

static int32_t step(const uuv_link* link, uuv_controller_state* state, uint32_t arg,
                    const double* in, double* out) {
    static uuv_measurement m;
    static uuv_reference r;
    static uuv_command cmd;
    double t0, t1;
    int32_t status;
    int phase = parse(arg, in, &m, &r);
    t0 = link->clock_us(link->context);
    status = uuv_controller_set_phase(state, phase);
    status |= uuv_controller_step(state, &m, &r, &cmd);
    t1 = link->clock_us(link->context);
    memset(out, 0, sizeof(double) * SIL_RES_VALUES);
    out[SIL_RES_PHASE] = cmd.phase;
    out[SIL_RES_HOLD] = cmd.hold;
    out[SIL_RES_OK] = cmd.ok;
    out[SIL_RES_DT] = cmd.dt;
    out[SIL_RES_HORIZON] = cmd.horizon;
    out[SIL_RES_N_SLACK] = cmd.n_slack;
    out[SIL_RES_RESIDUAL] = cmd.residual;
    out[SIL_RES_QP_ITERATIONS] = cmd.qp_iterations;
    out[SIL_RES_FAILURES] = (double)state->failures;
    out[SIL_RES_REJECTED] = (double)state->rejected;
    out[SIL_RES_SOLVE_US] = t1 - t0;
    memcpy(out + SIL_RES_TAU_START, cmd.tau_start, sizeof(cmd.tau_start));
    memcpy(out + SIL_RES_TAU_END, cmd.tau_end, sizeof(cmd.tau_end));
    memcpy(out + SIL_RES_SLACK, cmd.slack, sizeof(double) * cmd.n_slack);
    memcpy(out + SIL_RES_Y_PRED, cmd.y_pred, sizeof(double) * UUV_N_OUTPUTS * cmd.horizon);
    return status;
}

static void complain(const uuv_link* link, const char* text, unsigned value) {
    if (link->error) link->error(link->context, text, value);
}

int uuv_link_serve(const uuv_link* link, uuv_controller_state* state) {
    static double in[SIL_REQ_VALUES], out[FRAME_VALUES], allocation[SIL_RECONF_VALUES];
    unsigned char header[HEADER_BYTES];
    while (link->read(link->context, header, HEADER_BYTES)) {
        uint32_t magic = get_u32(header), seq = get_u32(header + 8), arg = get_u32(header + 12);
        unsigned version = header[4] | (unsigned)(header[5] << 8);
        unsigned kind = header[6] | (unsigned)(header[7] << 8);
        if (magic != MAGIC_REQUEST) {
            complain(link, "bad frame magic", magic);
            return 3;
        }
        if (version != SIL_VERSION) {
            complain(link, "bad frame version", version);
            return 3;
        }
        if ((kind == KIND_STEP || kind == KIND_ECHO) && !link->read(link->context, in, sizeof(in)))
            break;
        if (kind == KIND_HELLO) {
            memset(out, 0, sizeof(out));
            hello(link, state, out);
            reply(link, KIND_HELLO, seq, 0, out, SIL_RES_VALUES);
        } else if (kind == KIND_STEP) {
            int32_t status = step(link, state, arg, in, out);
            reply(link, KIND_STEP, seq, status, out, SIL_RES_VALUES);
        } else if (kind == KIND_ECHO) {
            int32_t parsed = echo(arg, in, out);
            reply(link, KIND_ECHO, seq, parsed, out, SIL_REQ_VALUES);
        } else if (kind == KIND_RECONFIGURE) { /* arg: the sender's thruster count */
            int32_t status;
            if (arg != UUV_N_THRUSTERS) {
                complain(link, "bad RECONFIGURE thruster count", arg);
                return 3;
            }
            if (!link->read(link->context, allocation, sizeof(allocation))) break;
            status = uuv_controller_reconfigure(state, allocation + SIL_RECONF_PINV,
                                                allocation + SIL_RECONF_LOWER,
                                                allocation + SIL_RECONF_UPPER);
            memset(out, 0, sizeof(out));
            reply(link, KIND_RECONFIGURE, seq, status, out, SIL_RES_VALUES);
        } else if (kind == KIND_SHUTDOWN) {
            memset(out, 0, sizeof(out));
            reply(link, KIND_SHUTDOWN, seq, 0, out, SIL_RES_VALUES);
            return 0;
        } else {
            complain(link, "unknown request kind", kind);
            return 3;
        }
    }
    return 0;
}
