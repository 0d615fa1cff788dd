/* Memory map of QEMU's mps2-an386 (Cortex-M4) and mps2-an500 (Cortex-M7): 4 MB of code RAM
   at 0x0 (loaded by -kernel, read as flash) and 4 MB of data RAM at 0x20000000. No heap. */
MEMORY
{
  CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
  RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)
EXTERN(spb_vector_table)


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

  /* Heap trap (src/heap_trap.cpp): the only _sbrk lives here and must be garbage-collected,
     so any reachable malloc, operator new or exception fails the link. */
  .spb_heap_trap :
  {
    *(.spb_heap_trap)
  } > CODE
  ASSERT(SIZEOF(.spb_heap_trap) == 0, "spb firmware: heap use (malloc, operator new or an exception) is reachable; see the map file")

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
