/* Processor-in-the-loop firmware: the C controller runtime (both phases, DAQP) on the
 * Cortex-M of QEMU's mps2-an500 (Cortex-M7) or mps2-an386 (Cortex-M4F), serving the SIL
 * protocol's frames (uuv_link.h) on the board's UART0 exactly as uuv_sil serves them on
 * its pipe.
 *
 * All memory is static (the runtime's state in .bss, no heap). A STEP response's solve_us
 * is the board's own time around the step, read from SysTick on the 25 MHz processor
 * clock: run under `qemu-system-arm -icount shift=0`, QEMU advances that time by exactly
 * 1 ns per executed instruction, so solve_us * 1000 is the step's instruction count (to
 * the 40 instructions of one SysTick period). The stack is painted at start; HELLO reports
 * its high-water mark so far. The image ends its run through semihosting after SHUTDOWN.
 */
#include <stdint.h>

#include "firmware.h"
#include "uuv_link.h"

/* CMSDK APB UART0 (QEMU hw/char/cmsdk-apb-uart.c): one byte each way, polled. */
#define UART0_BASE 0x40004000u
#define UART_DATA (*(volatile uint32_t *)(UART0_BASE + 0x00u))
#define UART_STATE (*(volatile uint32_t *)(UART0_BASE + 0x04u))
#define UART_CTRL (*(volatile uint32_t *)(UART0_BASE + 0x08u))
#define UART_BAUDDIV (*(volatile uint32_t *)(UART0_BASE + 0x10u))
#define UART_STATE_TX_FULL 1u
#define UART_STATE_RX_FULL 2u
#define UART_CTRL_TX_RX 3u
#define UART_MIN_BAUDDIV 16u
/* Idle iterations between two polls of an empty receiver: each poll takes QEMU's I/O lock,
 * which its main loop needs to hand over the next byte (a tight loop slows the link 1.4x);
 * the step's own time is not affected. */
#define UART_POLL_SPIN 2000

/* SysTick on the processor clock, counting down over its full 24 bits. */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_ENABLE_PROCESSOR_CLOCK 5u
#define SYST_MASK 0xFFFFFFu
#define PROCESSOR_CLOCK_HZ 25000000.0 /* SYSCLK of mps2-an500 and mps2-an386 */

#define STACK_PAINT 0x5AC4C0DEu
#define STACK_MARGIN_WORDS 64u /* left unpainted below the live frame at start */

extern uint32_t __stack_bottom__, __stack_top__;

static uuv_controller_state state;
static uint32_t ticks_high; /* the SysTick periods elapsed, counted on each read */
static uint32_t last_count;

static int uart_read(void *context, void *buffer, size_t bytes) {
    unsigned char *p = buffer;
    (void)context;
    while (bytes--) {
        while (!(UART_STATE & UART_STATE_RX_FULL)) {
            volatile int spin;
            for (spin = 0; spin < UART_POLL_SPIN; ++spin) {
            }
        }
        *p++ = (unsigned char)(UART_DATA & 0xFFu);
    }
    return 1;
}

static void uart_write(void *context, const void *buffer, size_t bytes) {
    const unsigned char *p = buffer;
    (void)context;
    while (bytes--) {
        while (UART_STATE & UART_STATE_TX_FULL) {
        }
        UART_DATA = *p++;
    }
}

static void uart_flush(void *context) { (void)context; }

/* SysTick time [us], counting one wrap between two reads: the frame loop reads it before
 * and after each step, so a step's difference is exact up to one SysTick period (0.67 s,
 * 671 M instructions under -icount shift=0); the offset it carries across the waits for
 * the next frame cancels in that difference. */
static double board_us(void *context) {
    uint32_t count = SYST_CVR & SYST_MASK;
    (void)context;
    if (count > last_count) ++ticks_high; /* wrapped since the last read */
    last_count = count;
    return ((double)ticks_high * (SYST_MASK + 1.0) + (double)(SYST_MASK - count)) * 1e6 /
           PROCESSOR_CLOCK_HZ;
}

static void paint_stack(void) {
    uint32_t *word = &__stack_bottom__;
    uint32_t *live = (uint32_t *)__builtin_frame_address(0) - STACK_MARGIN_WORDS;
    while (word < live) *word++ = STACK_PAINT;
}

static double stack_high_water(void *context) {
    const uint32_t *word = &__stack_bottom__;
    (void)context;
    while (word < &__stack_top__ && *word == STACK_PAINT) ++word;
    return (double)((uintptr_t)&__stack_top__ - (uintptr_t)word);
}

static void report(void *context, const char *text, unsigned value) {
    (void)context;
    (void)value;
    semihost_write0("pil: ");
    semihost_write0(text);
    semihost_write0("\n");
}

int main(void) {
    const uuv_link link = {uart_read,        uart_write, uart_flush, board_us,
                           stack_high_water, report,     0};
    uuv_controller_config config;
    paint_stack();
    UART_BAUDDIV = UART_MIN_BAUDDIV;
    UART_CTRL = UART_CTRL_TX_RX;
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0;
    SYST_CSR = SYST_ENABLE_PROCESSOR_CLOCK;
    last_count = SYST_CVR & SYST_MASK;
    uuv_controller_default_config(&config);
    if (uuv_controller_init(&state, &config) != UUV_OK) {
        report(0, "bad configuration", 0);
        return 2;
    }
    return uuv_link_serve(&link, &state);
}
