/* Semihosting file calls by BKPT 0xAB: r0 = operation, r1 = a block of arguments. */
#include "file_io.h"

#include <stdint.h>
#include <string.h>

#define SYS_OPEN 0x01u
#define SYS_CLOSE 0x02u
#define SYS_WRITE 0x05u
#define SYS_READ 0x06u

static uint32_t call(uint32_t operation, const uint32_t *arguments)
{
    register uint32_t r0 __asm__("r0") = operation;
    register const uint32_t *r1 __asm__("r1") = arguments;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

int sh_open(const char *name, int mode)
{
    const uint32_t arguments[3] = {(uint32_t)(uintptr_t)name, (uint32_t)mode,
                                   (uint32_t)strlen(name)};
    return (int)call(SYS_OPEN, arguments);
}

size_t sh_read(int handle, void *to, size_t bytes)
{
    const uint32_t arguments[3] = {(uint32_t)handle, (uint32_t)(uintptr_t)to, (uint32_t)bytes};
    return (size_t)call(SYS_READ, arguments);
}

size_t sh_write_file(int handle, const void *from, size_t bytes)
{
    const uint32_t arguments[3] = {(uint32_t)handle, (uint32_t)(uintptr_t)from,
                                   (uint32_t)bytes};
    return (size_t)call(SYS_WRITE, arguments);
}

void sh_close(int handle)
{
    const uint32_t arguments[1] = {(uint32_t)handle};
    (void)call(SYS_CLOSE, arguments);
}
