/* Host files through semihosting (SYS_OPEN, SYS_READ, SYS_WRITE, SYS_CLOSE), relative to the
 * emulator's working directory. Each returns what the call returns: a handle (-1 on error),
 * or the bytes not transferred (0 when all were). */
#ifndef SMO_FILE_IO_H
#define SMO_FILE_IO_H

#include <stddef.h>

#define SH_READ 1 /* "rb" */
#define SH_WRITE 5 /* "wb" */

int sh_open(const char *name, int mode);
size_t sh_read(int handle, void *to, size_t bytes);
size_t sh_write_file(int handle, const void *from, size_t bytes);
void sh_close(int handle);

#endif
