/* ARM semihosting operations (the "Semihosting for AArch32 and AArch64"
 * specification): SYS_OPEN 0x01, SYS_WRITE 0x05, SYS_WRITE0 0x04, SYS_EXIT 0x18. */
#include "semihost.h"

#include <string.h>

static int semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void semihost_puts(const char *s)
{
    (void)semihost(0x04, s);
}

int semihost_open_wb(const char *path)
{
    const uint32_t a[3] = {(uint32_t)(uintptr_t)path, 5u /* "wb" */, (uint32_t)strlen(path)};
    return semihost(0x01, a);
}

int semihost_write(int handle, const void *buf, size_t n)
{
    const uint32_t a[3] = {(uint32_t)handle, (uint32_t)(uintptr_t)buf, (uint32_t)n};
    return semihost(0x05, a);
}

void semihost_exit(int code)
{
    /* ADP_Stopped_ApplicationExit (QEMU exits 0) or RunTimeErrorUnknown (exits 1) */
    (void)semihost(0x18, (const void *)(uintptr_t)(code == 0 ? 0x20026u : 0x20023u));
    for (;;) {
    }
}
