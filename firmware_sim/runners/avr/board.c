/* What the AVR test program needs beyond avr-libc, for simavr: its text out through USART0
 * (simavr prints each line it sends), the stack painted before main by a constructor, and the
 * end of the run. avr-libc's exit disables interrupts and then spins; the sleep in .fini1,
 * which exit runs before spinning, stops it first, and simavr ends a run that sleeps with
 * interrupts off. */
#include <avr/io.h>

#include "semihosting.h"
#include "stack.h"

static void __attribute__((constructor)) paint_before_main(void)
{
    paint_stack();
}

__asm__(".section .fini1,\"ax\",@progbits\n\tsleep\n\t.text");

void sh_write(const char *text)
{
    UCSR0B = (uint8_t)(1u << TXEN0);
    for (; *text != '\0'; ++text) {
        while ((UCSR0A & (1u << UDRE0)) == 0u) {
        }
        UDR0 = (uint8_t)*text;
    }
}
