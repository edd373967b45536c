/* Semihosting: the debugger (here QEMU) writes our text and ends the run. Each core's folder
 * implements it (cortex_m/semihosting.c by BKPT; riscv/board.c through picolibc's semihosted
 * stdio, whose crt0 ends the run itself, so that only startup code of our own calls sh_exit;
 * avr/board.c through the USART that simavr prints). */
#ifndef SMO_SEMIHOSTING_H
#define SMO_SEMIHOSTING_H

void sh_write(const char *text);
void sh_exit(int failed) __attribute__((noreturn));

#endif
