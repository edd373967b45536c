#include "stack.h"

#include <stdint.h>

extern uint32_t __stack_limit, __stack_top;

#define STACK_PAINT 0xC5C5C5C5u

void paint_stack(void)
{
    /* from the stack limit up to a little below this function's own frame */
    uint32_t *paint = &__stack_limit;
    const uint32_t *here = (const uint32_t *)__builtin_frame_address(0);
    while (paint < here - 16) {
        *paint++ = STACK_PAINT;
    }
}

unsigned long stack_high_water(void)
{
    const uint32_t *paint = &__stack_limit;
    while (paint < &__stack_top && *paint == STACK_PAINT) {
        ++paint;
    }
    return (unsigned long)((const char *)&__stack_top - (const char *)paint);
}
