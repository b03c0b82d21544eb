/* STM32F405xG: 1 MiB flash at 0x08000000, 128 KiB main SRAM at 0x20000000
 * (plus 64 KiB CCM at 0x10000000, unused). The last 1 KiB of SRAM holds
 * the ECU parameter block (hilsim/ecu_params.h): outside every section, so
 * start-up neither loads nor clears it. QEMU's netduinoplus2 maps the same. */
MEMORY
{
	FLASH  (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
	RAM    (rwx) : ORIGIN = 0x20000000, LENGTH = 127K
	PARAMS (rw)  : ORIGIN = 0x2001FC00, LENGTH = 1K
}

ENTRY(hs_reset_handler)
_estack = ORIGIN(RAM) + LENGTH(RAM);
/* an address, not a section: the ELF loads nothing there, so the block
 * QEMU's loader (or a debugger) put in place survives */
hs_param_block = ORIGIN(PARAMS);
_min_stack = 4K;

SECTIONS
{
	.isr_vector : { KEEP(*(.isr_vector)) } > FLASH
	.text : {
		*(.text*)
		*(.rodata*)
		. = ALIGN(4);
	} > FLASH
	.ARM.exidx : { *(.ARM.exidx*) } > FLASH
	_sidata = LOADADDR(.data);
	.data : {
		_sdata = .;
		*(.data*)
		. = ALIGN(4);
		_edata = .;
	} > RAM AT > FLASH
	.bss (NOLOAD) : {
		_sbss = .;
		*(.bss*)
		*(COMMON)
		. = ALIGN(4);
		_ebss = .;
	} > RAM
	ASSERT(_ebss + _min_stack <= _estack, "RAM: .data + .bss leave less than 4 KiB of stack")
}
