/* What newlib-nano's printf needs on the emulated core: _write sends stdout and stderr to
 * semihosting (sh_write), _sbrk hands out a small static pool for stdio's buffers. */
#include <errno.h>
#include <stddef.h>
#include <stdint.h>

#include "semihosting.h"

int _write(int file, const char *text, int length);
void *_sbrk(ptrdiff_t increment);

int _write(int file, const char *text, int length)
{
    char chunk[65];
    int done = 0;
    (void)file;
    while (done < length) {
        int n = (length - done < 64) ? length - done : 64;
        int k;
        for (k = 0; k < n; ++k) {
            chunk[k] = text[done + k];
        }
        chunk[n] = '\0';
        sh_write(chunk);
        done += n;
    }
    return length;
}

void *_sbrk(ptrdiff_t increment)
{
    static uint8_t pool[4096] __attribute__((aligned(8)));
    static size_t used = 0u;
    void *start = &pool[used];
    if (increment < 0 || (size_t)increment > sizeof pool - used) {
        errno = ENOMEM;
        return (void *)-1;
    }
    used += (size_t)increment;
    return start;
}
