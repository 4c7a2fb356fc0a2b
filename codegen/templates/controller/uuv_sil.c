/* uuv_sil: the controller runtime as its own process, for software-in-the-loop runs.
 *
 * Reads request frames on stdin and answers each with one response frame on stdout, until
 * a SHUTDOWN request or end of input. Frames are fixed-size and little-endian (see
 * README.md): a 16-byte header {u32 magic, u16 version, u16 kind, u32 seq, u32 arg}, then
 * float64 values (STEP requests and every response; HELLO and SHUTDOWN requests are the
 * header alone). HELLO answers with the build's sizes and phases; STEP (arg: bit 0 lag
 * measured, bit 1 current given, bits 8-15 the phase to fly) runs one control period.
 *   uuv_sil [--max-failures N]    zero force after N failed steps in a row (default never)
 */
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "uuv_controller.h"

#define SIL_VERSION 1
#define MAGIC_REQUEST 0x51565555u  /* "UUVQ" */
#define MAGIC_RESPONSE 0x52565555u /* "UUVR" */
enum { KIND_HELLO = 1, KIND_STEP = 2, KIND_SHUTDOWN = 3 };
#define HEADER_BYTES 16
#define REQUEST_VALUES (25 + 6 * UUV_MAX_HORIZON)
#define RESPONSE_VALUES (20 + UUV_MAX_SLACK + UUV_N_OUTPUTS * UUV_MAX_HORIZON)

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

static void reply(uint16_t kind, uint32_t seq, int32_t status, const double* values) {
    unsigned char header[HEADER_BYTES];
    put_u32(header, MAGIC_RESPONSE);
    header[4] = SIL_VERSION & 0xff;
    header[5] = SIL_VERSION >> 8;
    header[6] = (unsigned char)(kind & 0xff);
    header[7] = (unsigned char)(kind >> 8);
    put_u32(header + 8, seq);
    put_u32(header + 12, (uint32_t)status);
    fwrite(header, 1, HEADER_BYTES, stdout);
    fwrite(values, sizeof(double), RESPONSE_VALUES, stdout);
    fflush(stdout);
}

static void hello(double* out) {
    int p;
    out[0] = SIL_VERSION;
    out[1] = UUV_MAX_HORIZON;
    out[2] = UUV_MAX_SLACK;
    out[3] = UUV_N_PHASES;
    out[4] = state.config.initial_phase;
    for (p = 0; p < UUV_N_PHASES; ++p) {
        const uuv_phase_config* c = &state.config.phases[p];
        double* row = out + 5 + 5 * p;
        row[0] = c->dt;
        row[1] = c->hold;
        row[2] = c->horizon;
        row[3] = c->moves;
        row[4] = c->n_slack;
    }
}

static int32_t step(uint32_t arg, const double* in, double* out) {
    static uuv_measurement m;
    static uuv_reference r;
    static uuv_command cmd;
    struct timespec t0, t1;
    int32_t status;
    int phase = (int)((arg >> 8) & 0xff), i;
    m.has_lag = (arg & 1u) != 0;
    m.has_current = (arg & 2u) != 0;
    r.horizon = in[0] >= 1 && in[0] <= UUV_MAX_HORIZON ? (int)in[0] : -1; /* -1: refused */
    memcpy(m.state, in + 1, sizeof(m.state));
    memcpy(m.lag, in + 11, sizeof(m.lag));
    memcpy(m.current, in + 21, sizeof(m.current));
    r.psi_ms = in[24];
    memcpy(r.pose, in + 25, sizeof(double) * UUV_N_OUTPUTS * UUV_MAX_HORIZON);
    memcpy(r.depth_limit, in + 25 + UUV_N_OUTPUTS * UUV_MAX_HORIZON,
           sizeof(double) * UUV_MAX_HORIZON);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    status = uuv_controller_set_phase(&state, phase);
    status |= uuv_controller_step(&state, &m, &r, &cmd);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    memset(out, 0, sizeof(double) * RESPONSE_VALUES);
    out[0] = cmd.phase;
    out[1] = cmd.hold;
    out[2] = cmd.ok;
    out[3] = cmd.dt;
    out[4] = cmd.horizon;
    out[5] = cmd.n_slack;
    out[6] = cmd.residual;
    out[7] = (double)state.failures;
    out[8] = (double)state.rejected;
    out[9] = elapsed_us(&t0, &t1);
    for (i = 0; i < UUV_N_INPUTS; ++i) {
        out[10 + i] = cmd.tau_start[i];
        out[15 + i] = cmd.tau_end[i];
    }
    memcpy(out + 20, cmd.slack, sizeof(double) * cmd.n_slack);
    memcpy(out + 20 + UUV_MAX_SLACK, cmd.y_pred, sizeof(double) * UUV_N_OUTPUTS * cmd.horizon);
    return status;
}

int main(int argc, char** argv) {
    static double in[REQUEST_VALUES], out[RESPONSE_VALUES];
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
        if (kind == KIND_STEP && !read_exact(in, sizeof(in))) break;
        if (kind == KIND_HELLO) {
            memset(out, 0, sizeof(out));
            hello(out);
            reply(KIND_HELLO, seq, 0, out);
        } else if (kind == KIND_STEP) {
            int32_t status = step(arg, in, out);
            reply(KIND_STEP, seq, status, out);
        } else if (kind == KIND_SHUTDOWN) {
            memset(out, 0, sizeof(out));
            reply(KIND_SHUTDOWN, seq, 0, out);
            return 0;
        } else {
            fprintf(stderr, "uuv_sil: unknown request kind %u\n", kind);
            return 3;
        }
    }
    return 0;
}
