/* Cortex-M test firmware for the exported MPC steps, written by `uuv-casadi codegen`.
 *
 * What main.c runs: one fw_phase per exported phase (records.h, generated), each with its
 * recorded inputs compiled into the image and statically allocated work arrays (no heap).
 * Output goes through Arm semihosting (startup.c), so the image needs no UART driver and
 * runs unchanged under `qemu-system-arm -semihosting` or a debug probe.
 */
#ifndef UUV_FIRMWARE_H
#define UUV_FIRMWARE_H

#ifndef casadi_real
#define casadi_real double
#endif

#ifndef casadi_int
#define casadi_int long long int
#endif

/* One exported step function (CasADi's calling convention), its records and work arrays. */
struct fw_phase {
    const char *name;
    int (*step)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w,
                int mem);
    casadi_int (*n_in)(void);
    casadi_int (*n_out)(void);
    const casadi_int *(*sparsity_in)(casadi_int i);
    const casadi_int *(*sparsity_out)(casadi_int i);
    int (*work)(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);
    int (*checkout)(void);
    void (*release)(int mem);
    void (*incref)(void);
    void (*decref)(void);
    const casadi_real *records; /* n_records x n_in_values, one record after the other */
    casadi_int n_records, n_in_values, n_out_values;
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
    casadi_real *outputs; /* n_out_values */
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
};

/* Semihosting (startup.c): print a NUL-terminated string on the host; stop the program. */
void semihost_write0(const char *text);
void semihost_exit(int ok) __attribute__((noreturn));

#endif
