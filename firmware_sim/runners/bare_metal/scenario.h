/* The scenario table that main.c feeds through ESTIMATOR_step, written into table.c by
 * firmware_sim/runners/bare_metal.py. It lives in flash. AVR's flash is not in its data address space
 * (const data would be copied into its 8 KiB of RAM), so there it is put in program memory and
 * each row is copied out before its step (scenario_row). ESTIMATOR and ESTIMATOR_HEADER come
 * from the build. */
#ifndef SMO_SCENARIO_H
#define SMO_SCENARIO_H

#include <stddef.h>

#include ESTIMATOR_HEADER

#define PASTE(a, b) a##b
#define JOIN(a, b) PASTE(a, b) /* expands ESTIMATOR before pasting */
#define API(suffix) JOIN(ESTIMATOR, suffix)

#if defined(__AVR__)
#include <avr/pgmspace.h>
#define IN_FLASH PROGMEM
#else
#define IN_FLASH
#endif

extern const API(_input_t) scenario[] IN_FLASH;
extern const size_t scenario_count;

#endif
