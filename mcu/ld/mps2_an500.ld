/* QEMU's mps2-an500 (Cortex-M7 FPGA image AN500): ZBT SSRAM1 4 MB at 0x00000000 holds the code (the
   vector table at 0, where the core reads its reset SP and PC), ZBT SSRAM2/3 4 MB at 0x20000000 the
   data, then the heap, and at its top the stack. */
STACK_SIZE = 64K;
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M - 64K
    STACK (rw)  : ORIGIN = 0x20000000 + 4M - 64K, LENGTH = 64K
}
REGION_ALIAS("HEAP", RAM);
INCLUDE sections.ld
