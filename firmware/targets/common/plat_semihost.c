/* The console, host file and exit of the platform layer over ARM semihosting:
 * the QEMU images of every target (MPS2; the STM32F405 without CONSOLE_USART3). */
#include "platform.h"
#include "semihost.h"

void plat_puts(const char *s)
{
    semihost_puts(s);
}

void plat_exit(int code)
{
    semihost_exit(code);
}

int plat_diag_open(const char *path)
{
    return semihost_open_wb(path);
}

int plat_diag_write(int handle, const void *buf, uint32_t n)
{
    return semihost_write(handle, buf, n);
}
