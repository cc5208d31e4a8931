/*
 * The cost of the Q-format operations (vdc_q.h) on the target: each one called
 * QB_N times on operands that vary (a table of QB_N values of every
 * magnitude), timed with the cycle counter, less the same loop with no call.
 * Prints "QOP name instructions_per_call" (from INSNS_PER_TICK) and END. The _inline
 * ones are vdc_q_inline.h's, their shift a constant.
 */
#include <stdint.h>

#include "platform.h"
#include "vdc/vdc_q.h"
#include "vdc/vdc_q_inline.h"

#define QB_N 1024

static vdc_q_t A[QB_N], B[QB_N];
static volatile vdc_q_t SINK;

/* operands of every magnitude and both signs, from a xorshift generator (positive for the square roots) */
static void fill(void)
{
    uint32_t x = 2463534242u;
    int i;
    for (i = 0; i < QB_N; ++i) {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        A[i] = (vdc_q_t)(x >> (x & 15u));
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        B[i] = (vdc_q_t)((x >> (x & 15u)) | 1u);
    }
}

static void report(const char *name, uint32_t ticks, uint32_t empty)
{
    char line[64], *p = line;
    const uint32_t per = ticks > empty ? (ticks - empty) * plat_insns_per_tick() / QB_N : 0u;
    const char *s = name;
    *p++ = 'Q';
    *p++ = 'O';
    *p++ = 'P';
    *p++ = ' ';
    while (*s != '\0') {
        *p++ = *s++;
    }
    *p++ = ' ';
    p = plat_fmt_dec(p, per);
    *p++ = '\n';
    *p = '\0';
    plat_puts(line);
}

#define TIME(name, expr)                                                                                              \
    do {                                                                                                              \
        uint32_t t0, t1;                                                                                              \
        int i;                                                                                                        \
        t0 = plat_ticks();                                                                                            \
        for (i = 0; i < QB_N; ++i) {                                                                                  \
            SINK = (expr);                                                                                            \
        }                                                                                                             \
        t1 = plat_ticks();                                                                                            \
        report(name, t1 - t0, empty);                                                                                 \
    } while (0)

int main(void)
{
    uint32_t sat = 0u, empty, t0, t1;
    vdc_q_t s, c;
    int i;
    plat_init();
    fill();
    t0 = plat_ticks();
    for (i = 0; i < QB_N; ++i) {
        SINK = A[i] ^ B[i]; /* the loop, the loads and the store alone */
    }
    t1 = plat_ticks();
    empty = t1 - t0;
    plat_put_kv("INSNS_PER_TICK", plat_insns_per_tick());
    plat_put_kv("QB_N", QB_N);
    TIME("add", vdc_q_add(A[i], B[i], &sat));
    TIME("mul", vdc_q_mul(A[i], 20, B[i], 24, 22, &sat));
    TIME("mul_inline", vdc_q_mul_n(A[i], B[i], 20 + 24 - 22, &sat));
    TIME("add_inline", vdc_q_add_n(A[i], B[i], &sat));
    TIME("shift", vdc_q_shift(A[i], 20, 24, &sat));
    TIME("recip", vdc_q_recip(B[i], 20, 24, &sat));
    TIME("div", vdc_q_div(A[i], 20, B[i], 24, 22, &sat));
    TIME("rsqrt", vdc_q_rsqrt(B[i] & 0x7FFFFFFF, 20, 24, &sat));
    TIME("sqrt", vdc_q_sqrt(B[i] & 0x7FFFFFFF, 20, 24, &sat));
    TIME("sincos", (vdc_q_sincos(A[i] >> 4, 27, &s, &c), s ^ c));
    plat_put_kv("SATURATIONS", sat);
    plat_puts("END\n");
    return 0;
}
