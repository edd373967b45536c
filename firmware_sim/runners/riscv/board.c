/* What the RISC-V test program needs beyond picolibc: its text out through picolibc's
 * semihosted stdout, and the stack painted before main by a constructor, which picolibc's
 * crt0 runs after setting up .data and .bss. crt0 also ends the run by semihosting with main's
 * result, and its trap handler prints the registers and exits with 1. */
#include <stdio.h>

#include "semihosting.h"
#include "stack.h"

static void __attribute__((constructor)) paint_before_main(void)
{
    paint_stack();
}

void sh_write(const char *text)
{
    (void)fputs(text, stdout);
}
