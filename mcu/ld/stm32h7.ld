/* An STM32H7-class part (STM32H743/753: flash 2 MB at 0x08000000, DTCM 128 kB at 0x20000000, AXI SRAM
   512 kB at 0x24000000, SRAM1-3 288 kB at 0x30000000; SRAM4 and backup SRAM left free). The image built
   with HEX_SMALL_RAM (make mcu-image MCU_MAP=stm32h7, docs/mcu.md) links here; objects by bank:
     DTCM     the stack (32 kB: the PIL run's high-water mark is under 19 kB; zero wait states, not
              behind the M7's caches). The loop libraries keep no static data of their own (their
              .bss is empty: every object is built by the program), so nothing else needs placing here
     AXI SRAM the heap: what the program builds at init (the controller with its telemetry ring, the
              two correction sets, on the PIL image also the simulated nodes, bus and plant)
     SRAM1-3  .data and .bss of everything else (newlib, libstdc++, the board, the simulation)
   The link fails when a bank overflows; the heap's size at run time is checked by tests/cli/test_mcu.sh
   (the same objects under QEMU, their sbrk peak against LENGTH(AXI)). */
STACK_SIZE = 32K;
MEMORY
{
    FLASH   (rx)  : ORIGIN = 0x08000000, LENGTH = 2M
    DTCM    (rw)  : ORIGIN = 0x20000000, LENGTH = 128K
    AXI     (rw)  : ORIGIN = 0x24000000, LENGTH = 512K
    SRAM123 (rw)  : ORIGIN = 0x30000000, LENGTH = 288K
}
REGION_ALIAS("RAM", SRAM123);
REGION_ALIAS("HEAP", AXI);
REGION_ALIAS("STACK", DTCM);

INCLUDE sections.ld
