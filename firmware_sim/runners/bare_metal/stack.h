/* The stack's high-water mark: paint_stack fills the stack below the caller's frame with a
 * pattern before main runs, stack_high_water counts the bytes that no longer hold it. The
 * linker script (or the link's --defsym) names the stack's ends __stack_limit and
 * __stack_top. */
#ifndef SMO_STACK_H
#define SMO_STACK_H

void paint_stack(void);
unsigned long stack_high_water(void);

#endif
