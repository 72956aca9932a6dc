/* Memory of QEMU's mps2-an386 (Cortex-M4F): code at 0x00000000, RAM at 0x20000000. The lengths
   are those of a typical 168 MHz Cortex-M4F part (1 MB flash, 128 KB SRAM), smaller than the
   board's 4 MB each, so an image that would not fit such a part fails to link. */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 1M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

/* Room kept free for the stack below __stack_top (the stack grows down towards .bss): the
   scenario's plant and, while it is built, its commissioning bench (about 5 KB each) live there. */
__stack_size = 16K;

SECTIONS
{
  .text :
  {
    KEEP(*(.vectors))          /* the vector table must sit at address 0 */
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .init_array :
  {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  /* Unwind tables of the C library's objects; nothing here throws, so they are kept only to
     satisfy references, and the symbol check proves no personality routine is linked. */
  .ARM.exidx :
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > FLASH

  .data :
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    __bss_start = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  __stack_top = ORIGIN(RAM) + LENGTH(RAM);
  ASSERT(__bss_end + __stack_size <= __stack_top, "RAM overflow: no room left for the stack")
}
