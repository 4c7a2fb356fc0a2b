/* uuv_sil: the controller runtime as its own process, for software-in-the-loop runs.
 *
 * Reads request frames on stdin and answers each with one response frame on stdout, until
 * a SHUTDOWN request or end of input. Frames are fixed-size and little-endian (see
 * docs/c-runtime.md): a 16-byte header {u32 magic, u16 version, u16 kind, u32 seq, u32 arg}, then
 * float64 values (STEP requests and every response; HELLO and SHUTDOWN requests are the
 * header alone). HELLO answers with the build's sizes and phases; STEP (arg: bit 0 lag
 * measured, bit 1 current given, bits 8-15 the phase to fly) runs one control period;
 * ECHO answers a STEP request's values as parsed (a test of the layout, nothing run).
 *   uuv_sil [--max-failures N]    zero force after N failed steps in a row (default never)
 */
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "uuv_controller.h"

#define MAGIC_REQUEST 0x51565555u  /* "UUVQ" */
#define MAGIC_RESPONSE 0x52565555u /* "UUVR" */
enum { KIND_HELLO = 1, KIND_STEP = 2, KIND_SHUTDOWN = 3, KIND_ECHO = 4 };
#define HEADER_BYTES 16
/* SIL_VERSION and every value's offset (SIL_REQ_*, SIL_RES_*, SIL_HELLO_*): generated in
 * uuv_controller_config.h from uuv_casadi/codegen/abi.py, as the Python client reads them. */
#define FRAME_VALUES (SIL_REQ_VALUES > SIL_RES_VALUES ? SIL_REQ_VALUES : SIL_RES_VALUES)

static uuv_controller_state state; /* the process's one controller (static: ~100 KB) */

static int read_exact(void* buffer, size_t bytes) {
    return fread(buffer, 1, bytes, stdin) == bytes;
}

static uint32_t get_u32(const unsigned char* p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void put_u32(unsigned char* p, uint32_t v) {
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16);
    p[3] = (unsigned char)(v >> 24);
}

static int little_endian(void) {
    const uint16_t probe = 1;
    return *(const unsigned char*)&probe == 1;
}

static double elapsed_us(const struct timespec* t0, const struct timespec* t1) {
    return (double)(t1->tv_sec - t0->tv_sec) * 1e6 + (double)(t1->tv_nsec - t0->tv_nsec) * 1e-3;
}

static void reply(uint16_t kind, uint32_t seq, int32_t status, const double* values,
                  size_t count) {
    unsigned char header[HEADER_BYTES];
    put_u32(header, MAGIC_RESPONSE);
    header[4] = SIL_VERSION & 0xff;
    header[5] = SIL_VERSION >> 8;
    header[6] = (unsigned char)(kind & 0xff);
    header[7] = (unsigned char)(kind >> 8);
    put_u32(header + 8, seq);
    put_u32(header + 12, (uint32_t)status);
    fwrite(header, 1, HEADER_BYTES, stdout);
    fwrite(values, sizeof(double), count, stdout);
    fflush(stdout);
}

static void hello(double* out) {
    int p;
    out[SIL_HELLO_VERSION] = SIL_VERSION;
    out[SIL_HELLO_MAX_HORIZON] = UUV_MAX_HORIZON;
    out[SIL_HELLO_MAX_SLACK] = UUV_MAX_SLACK;
    out[SIL_HELLO_N_MEASURED] = UUV_N_MEASURED;
    out[SIL_HELLO_N_INPUTS] = UUV_N_INPUTS;
    out[SIL_HELLO_N_OUTPUTS] = UUV_N_OUTPUTS;
    out[SIL_HELLO_N_PHASES] = UUV_N_PHASES;
    out[SIL_HELLO_INITIAL_PHASE] = state.config.initial_phase;
    out[SIL_HELLO_STATE_BYTES] = (double)sizeof(state);
    for (p = 0; p < UUV_N_PHASES; ++p) {
        const uuv_phase_config* c = &state.config.phases[p];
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

static int32_t step(uint32_t arg, const double* in, double* out) {
    static uuv_measurement m;
    static uuv_reference r;
    static uuv_command cmd;
    struct timespec t0, t1;
    int32_t status;
    int phase = parse(arg, in, &m, &r);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    status = uuv_controller_set_phase(&state, phase);
    status |= uuv_controller_step(&state, &m, &r, &cmd);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    memset(out, 0, sizeof(double) * SIL_RES_VALUES);
    out[SIL_RES_PHASE] = cmd.phase;
    out[SIL_RES_HOLD] = cmd.hold;
    out[SIL_RES_OK] = cmd.ok;
    out[SIL_RES_DT] = cmd.dt;
    out[SIL_RES_HORIZON] = cmd.horizon;
    out[SIL_RES_N_SLACK] = cmd.n_slack;
    out[SIL_RES_RESIDUAL] = cmd.residual;
    out[SIL_RES_QP_ITERATIONS] = cmd.qp_iterations;
    out[SIL_RES_FAILURES] = (double)state.failures;
    out[SIL_RES_REJECTED] = (double)state.rejected;
    out[SIL_RES_SOLVE_US] = elapsed_us(&t0, &t1);
    memcpy(out + SIL_RES_TAU_START, cmd.tau_start, sizeof(cmd.tau_start));
    memcpy(out + SIL_RES_TAU_END, cmd.tau_end, sizeof(cmd.tau_end));
    memcpy(out + SIL_RES_SLACK, cmd.slack, sizeof(double) * cmd.n_slack);
    memcpy(out + SIL_RES_Y_PRED, cmd.y_pred, sizeof(double) * UUV_N_OUTPUTS * cmd.horizon);
    return status;
}

int main(int argc, char** argv) {
    static double in[SIL_REQ_VALUES], out[FRAME_VALUES];
    unsigned char header[HEADER_BYTES];
    uuv_controller_config config;
    if (!little_endian()) {
        fprintf(stderr, "uuv_sil: the protocol is little-endian; this CPU is not\n");
        return 2;
    }
    uuv_controller_default_config(&config);
    if (argc == 3 && strcmp(argv[1], "--max-failures") == 0) {
        config.max_consecutive_failures = atoi(argv[2]);
    } else if (argc != 1) {
        fprintf(stderr, "usage: uuv_sil [--max-failures N]\n");
        return 2;
    }
    if (uuv_controller_init(&state, &config) != UUV_OK) {
        fprintf(stderr, "uuv_sil: bad configuration\n");
        return 2;
    }
    while (read_exact(header, HEADER_BYTES)) {
        uint32_t magic = get_u32(header), seq = get_u32(header + 8), arg = get_u32(header + 12);
        unsigned version = header[4] | (unsigned)(header[5] << 8);
        unsigned kind = header[6] | (unsigned)(header[7] << 8);
        if (magic != MAGIC_REQUEST || version != SIL_VERSION) {
            fprintf(stderr, "uuv_sil: bad frame (magic %08x, version %u)\n", magic, version);
            return 3;
        }
        if ((kind == KIND_STEP || kind == KIND_ECHO) && !read_exact(in, sizeof(in))) break;
        if (kind == KIND_HELLO) {
            memset(out, 0, sizeof(out));
            hello(out);
            reply(KIND_HELLO, seq, 0, out, SIL_RES_VALUES);
        } else if (kind == KIND_STEP) {
            int32_t status = step(arg, in, out);
            reply(KIND_STEP, seq, status, out, SIL_RES_VALUES);
        } else if (kind == KIND_ECHO) {
            int32_t parsed = echo(arg, in, out);
            reply(KIND_ECHO, seq, parsed, out, SIL_REQ_VALUES);
        } else if (kind == KIND_SHUTDOWN) {
            memset(out, 0, sizeof(out));
            reply(KIND_SHUTDOWN, seq, 0, out, SIL_RES_VALUES);
            return 0;
        } else {
            fprintf(stderr, "uuv_sil: unknown request kind %u\n", kind);
            return 3;
        }
    }
    return 0;
}
