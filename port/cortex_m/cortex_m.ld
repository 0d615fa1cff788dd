/* Memory map of QEMU's mps2-an386 (Cortex-M4) and mps2-an500 (Cortex-M7): 4 MB of code RAM
   at 0x0 (loaded by -kernel, read as flash) and 4 MB of data RAM at 0x20000000. No heap. */
MEMORY
{
  CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
  RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)
EXTERN(spb_vector_table)

/* Heap trap: newlib's malloc needs _sbrk and no library here defines it, so any heap use
   (malloc, operator new, exceptions) fails the link naming this symbol. */
PROVIDE(_sbrk = spb_heap_is_forbidden_in_firmware);

__stack_size__ = 64K;

SECTIONS
{
  .text :
  {
    KEEP(*(.isr_vector))
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > CODE

  .ARM.exidx :
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > CODE

  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > CODE

  /* The stack comes first: an overflow runs off the bottom of RAM and faults instead of
     silently overwriting .data or .bss. */
  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_limit__ = .;
    . += __stack_size__;
    __stack_top__ = .;
  } > RAM

  .data :
  {
    . = ALIGN(8);
    __data_start__ = .;
    *(.data .data.*)
    . = ALIGN(8);
    __data_end__ = .;
  } > RAM AT > CODE
  __data_load__ = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    . = ALIGN(8);
    __bss_start__ = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(8);
    __bss_end__ = .;
  } > RAM

  /DISCARD/ : { *(.ARM.attributes.discard) }
}

ASSERT(__stack_top__ <= ORIGIN(RAM) + LENGTH(RAM), "spb firmware: RAM overflow")
