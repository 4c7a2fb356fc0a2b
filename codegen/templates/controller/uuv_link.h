/* The SIL protocol's frame loop over any byte link: the host's pipe (uuv_sil.c) and the
 * Cortex-M7 board's UART (firmware/pil_main.c) serve the same frames with this one code.
 *
 * Frames are fixed-size and little-endian (docs/c-runtime.md): a 16-byte header {u32 magic,
 * u16 version, u16 kind, u32 seq, u32 arg}, then float64 values (STEP and ECHO requests and
 * every response; HELLO and SHUTDOWN requests are the header alone). HELLO answers with the
 * build's sizes and phases; STEP (arg: bit 0 lag measured, bit 1 current given, bits 8-15
 * the phase to fly) runs one control period; ECHO answers a STEP request's values as parsed
 * (a test of the layout, nothing run); RECONFIGURE (arg: the thruster count) carries a new
 * allocation (pinv, lower, upper: SIL_RECONF_*) for uuv_controller_reconfigure and answers
 * its status; SHUTDOWN answers and ends the loop. The value
 * offsets (SIL_*) are generated in uuv_controller_config.h from uuv_casadi/codegen/abi.py,
 * as the Python client reads them.
 */
#ifndef UUV_LINK_H
#define UUV_LINK_H

#include <stddef.h>

#include "uuv_controller.h"

/* What the loop needs from its link and its machine; `context` is passed back. */
typedef struct {
    /* Read exactly `bytes` bytes; 1 on success, 0 at the end of input. */
    int (*read)(void* context, void* buffer, size_t bytes);
    /* Write `bytes` bytes (a frame is written whole, then `flush`ed). */
    void (*write)(void* context, const void* buffer, size_t bytes);
    void (*flush)(void* context);
    /* A monotonic clock [us]: a STEP response's solve_us is its difference around the step. */
    double (*clock_us)(void* context);
    /* The stack's high-water mark so far [B] (HELLO's stack_bytes), -1 if not measured. */
    double (*stack_bytes)(void* context);
    /* One line about a bad frame, where the link has somewhere to say it (may be NULL). */
    void (*error)(void* context, const char* text, unsigned value);
    void* context;
} uuv_link;

/* Serve frames until SHUTDOWN or the end of input (returns 0) or a bad frame (returns 3). */
int uuv_link_serve(const uuv_link* link, uuv_controller_state* state);

#endif
