/* Linker script of the test firmware for QEMU's mps2-an386 (Arm MPS2 FPGA image AN386, a
 * Cortex-M4 with the single-precision FPU FPv4-SP: the single-precision build's board).
 * Memory map (QEMU hw/arm/mps2.c; `info mtree` in the QEMU monitor shows it):
 *   0x00000000  4 MB  ZBT SSRAM1: the CPU boots from the vector table at 0 (VTOR = 0);
 *                     code, constants (the recorded inputs) and the .data load image
 *   0x20000000  4 MB  ZBT SSRAM2/3: .data, .bss, the stack
 *   0x21000000 16 MB  PSRAM: .work, the step functions' work arrays (about 1 MB per phase,
 *                     the size class of a board's external RAM)
 * Every RAM of this machine is writable under QEMU; a real board would put SSRAM1's
 * contents in flash.
 */
ENTRY(Reset_Handler)

MEMORY
{
    SSRAM1 (rx)   : ORIGIN = 0x00000000, LENGTH = 4M
    SSRAM23 (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
    PSRAM (rw)    : ORIGIN = 0x21000000, LENGTH = 16M
}

STACK_SIZE = 64K;

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(8);
    } > SSRAM1

    .ARM.exidx :
    {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > SSRAM1

    .data : ALIGN(8)
    {
        __data_start__ = .;
        *(.data .data.*)
        . = ALIGN(8);
        __data_end__ = .;
    } > SSRAM23 AT > SSRAM1
    __data_load__ = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(8)
    {
        __bss_start__ = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(8);
        __bss_end__ = .;
    } > SSRAM23

    .stack (NOLOAD) : ALIGN(8)
    {
        __stack_bottom__ = .;
        . += STACK_SIZE;
        __stack_top__ = .;
    } > SSRAM23

    .work (NOLOAD) : ALIGN(8)
    {
        __work_start__ = .;
        *(.work .work.*)
        . = ALIGN(8);
        __work_end__ = .;
    } > PSRAM
}
