/* The parts of the platform layer that are the same on every target: the
 * stack's high-water mark (the linker scripts define _stack_bottom and
 * _estack) and the decimal lines of the console. */
#include "platform.h"

extern uint32_t _stack_bottom, _estack;

void plat_stack_paint(void)
{
    volatile uint32_t *w = &_stack_bottom;
    uint32_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    while ((uint32_t)w < sp - 256u) {
        *w++ = 0xA5A5A5A5u;
    }
}

uint32_t plat_stack_used(void)
{
    const uint32_t *w = &_stack_bottom;
    while (w < &_estack && *w == 0xA5A5A5A5u) {
        ++w;
    }
    return (uint32_t)((uintptr_t)&_estack - (uintptr_t)w);
}

char *plat_fmt_dec(char *p, uint32_t v)
{
    char tmp[12];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (n > 0) {
        *p++ = tmp[--n];
    }
    return p;
}

void plat_put_kv(const char *key, uint32_t v)
{
    char line[64], *p = line;
    while (*key != '\0' && p < line + 40) {
        *p++ = *key++;
    }
    *p++ = ' ';
    p = plat_fmt_dec(p, v);
    *p++ = '\n';
    *p = '\0';
    plat_puts(line);
}
