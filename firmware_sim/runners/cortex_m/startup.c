/* Reset and fault handling for the Cortex-M test program: copy .data, clear .bss, paint the
 * stack (for its high-water mark), enable the FPU where there is one, run main, exit through
 * semihosting. Every fault ends the emulator with a failure instead of hanging. */
#include <stdint.h>

#include "semihosting.h"
#include "stack.h"

extern uint32_t __data_load, __data_start, __data_end, __bss_start, __bss_end;
extern uint32_t __stack_top;
int main(void);

void reset_handler(void) __attribute__((noreturn));
void fault_handler(void) __attribute__((noreturn));

void reset_handler(void)
{
    uint32_t *from = &__data_load;
    uint32_t *to = &__data_start;
    while (to < &__data_end) {
        *to++ = *from++;
    }
    for (to = &__bss_start; to < &__bss_end; ++to) {
        *to = 0u;
    }
    paint_stack();
#if defined(__ARM_FP)
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20; /* CPACR: CP10 and CP11 full access */
    __asm__ volatile("dsb\n\tisb");
#endif
    sh_exit(main());
}

void fault_handler(void)
{
    sh_write("FAULT\n");
    sh_exit(1);
}

typedef void (*vector_t)(void);

__attribute__((section(".vectors"), used)) static const vector_t vectors[16] = {
    (vector_t)(uintptr_t)&__stack_top, reset_handler, fault_handler, fault_handler,
    fault_handler, fault_handler, fault_handler, 0, 0, 0, 0, fault_handler, fault_handler, 0,
    fault_handler, fault_handler,
};
