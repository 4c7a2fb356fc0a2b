/* Vector table, reset handler and semihosting for the Cortex-M test firmware.
 *
 * The reset handler enables the FPU (the step functions are compiled for the hard-float
 * ABI, so no floating-point instruction may run before), copies .data from its load
 * address, zeroes .bss and the .work section (the step functions' work arrays, placed in
 * a separate RAM by the linker script), calls main and exits through semihosting with
 * main's verdict. Any fault prints one line and exits with failure, so a crash ends the
 * QEMU run instead of hanging it.
 */
#include <stdint.h>

#include "firmware.h"

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)
#define CPACR_CP10_CP11_FULL (0xFu << 20)

#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define ADP_STOPPED_APPLICATION_EXIT 0x20026
#define ADP_STOPPED_RUN_TIME_ERROR 0x20023

/* Symbols of the linker script (mps2_an500.ld or mps2_an386.ld). */
extern uint32_t __data_load__, __data_start__, __data_end__;
extern uint32_t __bss_start__, __bss_end__, __work_start__, __work_end__, __stack_top__;

int main(void);
void Reset_Handler(void) __attribute__((noreturn));
void Fault_Handler(void) __attribute__((noreturn));

/* The 16 system exceptions; the firmware enables no interrupt, so no IRQ entries. */
__attribute__((section(".vectors"), used)) static const uintptr_t vectors[16] = {
    (uintptr_t)&__stack_top__,
    (uintptr_t)Reset_Handler,
    (uintptr_t)Fault_Handler, /* NMI */
    (uintptr_t)Fault_Handler, /* HardFault */
    (uintptr_t)Fault_Handler, /* MemManage */
    (uintptr_t)Fault_Handler, /* BusFault */
    (uintptr_t)Fault_Handler, /* UsageFault */
    0,
    0,
    0,
    0,
    (uintptr_t)Fault_Handler, /* SVCall */
    (uintptr_t)Fault_Handler, /* DebugMonitor */
    0,
    (uintptr_t)Fault_Handler, /* PendSV */
    (uintptr_t)Fault_Handler, /* SysTick */
};

/* One semihosting call: operation in r0, argument in r1, `bkpt 0xab` (Thumb). */
static uintptr_t semihost(uintptr_t op, uintptr_t arg) {
    register uintptr_t r0 __asm__("r0") = op;
    register uintptr_t r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void semihost_write0(const char *text) { (void)semihost(SYS_WRITE0, (uintptr_t)text); }

void semihost_exit(int ok) {
    /* 32-bit SYS_EXIT takes the reason itself; QEMU exits 0 for ApplicationExit, else 1. */
    (void)semihost(SYS_EXIT, ok ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUN_TIME_ERROR);
    for (;;) {
    }
}

void Fault_Handler(void) {
    semihost_write0("fault: the firmware took an exception\n");
    semihost_exit(0);
}

/* Kept out of line so that no code of it can be scheduled before the FPU is on. */
__attribute__((noinline)) static void init_memory(void) {
    const uint32_t *src = &__data_load__;
    uint32_t *dst;
    for (dst = &__data_start__; dst < &__data_end__;) *dst++ = *src++;
    for (dst = &__bss_start__; dst < &__bss_end__;) *dst++ = 0;
    for (dst = &__work_start__; dst < &__work_end__;) *dst++ = 0;
}

void Reset_Handler(void) {
    SCB_CPACR |= CPACR_CP10_CP11_FULL;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    init_memory();
    semihost_exit(main() == 0);
}
