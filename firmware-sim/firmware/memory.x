/* QEMU mps2-an386 (Cortex-M4): 4 MiB of code memory at 0, 4 MiB of RAM at 0x20000000.
   The one memory layout of this board: no build.rs writes another. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
