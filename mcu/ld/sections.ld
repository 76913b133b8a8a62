/* The image's sections, shared by the memory maps (mcu/ld/mps2_an500.ld, mcu/ld/stm32h7.ld). A map
   defines the regions FLASH (code, constants, .data's load image), RAM (.data, .bss), HEAP (newlib's
   sbrk, mcu/board/heap_trap.cpp) and STACK, and STACK_SIZE; it may place input files' sections in
   other banks by listing them before including this file (the first match places a section). */
ENTRY(Reset_Handler)

SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
    .text :
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init)) KEEP(*(.fini))
        . = ALIGN(4);
    } > FLASH
    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx : { __exidx_start = .; *(.ARM.exidx* .gnu.linkonce.armexidx.*); __exidx_end = .; } > FLASH
    .preinit_array : { PROVIDE_HIDDEN(__preinit_array_start = .); KEEP(*(.preinit_array)); PROVIDE_HIDDEN(__preinit_array_end = .); } > FLASH
    .init_array : { PROVIDE_HIDDEN(__init_array_start = .); KEEP(*(SORT(.init_array.*))); KEEP(*(.init_array)); PROVIDE_HIDDEN(__init_array_end = .); } > FLASH
    .fini_array : { PROVIDE_HIDDEN(__fini_array_start = .); KEEP(*(SORT(.fini_array.*))); KEEP(*(.fini_array)); PROVIDE_HIDDEN(__fini_array_end = .); } > FLASH

    .data : ALIGN(4)
    {
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH
    _sidata = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        _sbss = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM

    /* The heap: from the end of what the map put in HEAP to its end. */
    .heap (NOLOAD) : ALIGN(8) { __heap_start = .; } > HEAP
    __heap_end = ORIGIN(HEAP) + LENGTH(HEAP);
    PROVIDE(end = __heap_start);  /* librdimon's weak _sbrk names it; the board's own _sbrk is used */

    .stack (NOLOAD) : ALIGN(8)
    {
        __stack_bottom = .;
        . = . + STACK_SIZE;
        _estack = .;
    } > STACK
}
