/* uuv_sil: the controller runtime as its own process, for software-in-the-loop runs.
 *
 * Serves the SIL protocol's frames (uuv_link.h) on stdin and stdout until a SHUTDOWN
 * request or the end of input; solve_us is wall time (CLOCK_MONOTONIC).
 *   uuv_sil [--max-failures N]    zero force after N failed steps in a row (default never)
 */
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "uuv_link.h"

static uuv_controller_state state; /* the process's one controller (static) */

static int read_stdin(void* context, void* buffer, size_t bytes) {
    (void)context;
    return fread(buffer, 1, bytes, stdin) == bytes;
}

static void write_stdout(void* context, const void* buffer, size_t bytes) {
    (void)context;
    fwrite(buffer, 1, bytes, stdout);
}

static void flush_stdout(void* context) {
    (void)context;
    fflush(stdout);
}

static double monotonic_us(void* context) {
    struct timespec t;
    (void)context;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e6 + (double)t.tv_nsec * 1e-3;
}

static double not_measured(void* context) {
    (void)context;
    return -1.0;
}

static void report(void* context, const char* text, unsigned value) {
    (void)context;
    fprintf(stderr, "uuv_sil: %s (%u)\n", text, value);
}

static int little_endian(void) {
    const uint16_t probe = 1;
    return *(const unsigned char*)&probe == 1;
}

int main(int argc, char** argv) {
    const uuv_link link = {read_stdin,  write_stdout, flush_stdout, monotonic_us,
                           not_measured, report,       NULL};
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
    return uuv_link_serve(&link, &state);
}
