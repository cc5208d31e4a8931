#include "vdc/vdc_fastmath.h"

#include <stdint.h>
#include <string.h>

/* pi/2 in three parts for Cody-Waite (Cephes' DP1-DP3 doubled): the first two
 * have few enough bits that k * DP1 and k * DP2 are exact for |k| < 2^11 */
#define DP1 1.5703125f
#define DP2 4.837512969970703125e-4f
#define DP3 7.54978995489188216e-8f
#define TWO_OVER_PI 0.63661977236758134308f

static int32_t rnd_nearest_i(float x)
{
    /* round half away from zero without libm or a branch: x + copysign(0.5, x), truncated; |x| < 2^22 here */
    uint32_t b, h;
    float half;
    memcpy(&b, &x, sizeof b);
    h = 0x3F000000u | (b & 0x80000000u);
    memcpy(&half, &h, sizeof half);
    return (int32_t)(x + half);
}

/* sin and cos of r in [-pi/4, pi/4] (Cephes sinf / cosf coefficients) */
static float sin_kernel(float r)
{
    const float z = r * r;
    return ((-1.9515295891e-4f * z + 8.3321608736e-3f) * z - 1.6666654611e-1f) * z * r + r;
}

static float cos_kernel(float r)
{
    const float z = r * r;
    return ((2.443315711809948e-5f * z - 1.388731625493765e-3f) * z + 4.166664568298827e-2f) * z * z - 0.5f * z + 1.0f;
}

static float sincos_quadrant(float x, int want_cos)
{
    float k, r;
    int32_t q;
    if (x != x) {
        return x; /* NaN */
    }
    q = rnd_nearest_i(x * TWO_OVER_PI);
    k = (float)q;
    r = ((x - k * DP1) - k * DP2) - k * DP3;
    q = (q + (want_cos ? 1 : 0)) & 3;
    switch (q) {
    case 0:
        return sin_kernel(r);
    case 1:
        return cos_kernel(r);
    case 2:
        return -sin_kernel(r);
    default:
        return -cos_kernel(r);
    }
}

float vdc_sinf(float x)
{
    return sincos_quadrant(x, 0);
}

void vdc_sincosf(float x, float *s, float *c)
{
    /* one range reduction for both; the same kernels and quadrants as vdc_sinf, vdc_cosf: the same bits */
    float k, r, sk, ck;
    int32_t q;
    if (x != x) {
        *s = x;
        *c = x;
        return;
    }
    q = rnd_nearest_i(x * TWO_OVER_PI);
    k = (float)q;
    r = ((x - k * DP1) - k * DP2) - k * DP3;
    sk = sin_kernel(r);
    ck = cos_kernel(r);
    q &= 3;
    switch (q) {
    case 0:
        *s = sk;
        *c = ck;
        break;
    case 1:
        *s = ck;
        *c = -sk;
        break;
    case 2:
        *s = -sk;
        *c = -ck;
        break;
    default:
        *s = -ck;
        *c = sk;
        break;
    }
}

float vdc_cosf(float x)
{
    return sincos_quadrant(x, 1);
}

/* atan of t >= 0 (Cephes atanf) */
static float atan_pos(float t)
{
    float y0 = 0.0f, z;
    if (t > 2.414213562373095f) { /* tan(3 pi / 8) */
        y0 = 1.5707963267948966f;
        t = -1.0f / t;
    } else if (t > 0.4142135623730950f) { /* tan(pi / 8) */
        y0 = 0.7853981633974483f;
        t = (t - 1.0f) / (t + 1.0f);
    }
    z = t * t;
    return y0 + ((((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z - 3.33329491539e-1f) * z * t + t);
}

static int sign_bit(float v)
{
    uint32_t b;
    memcpy(&b, &v, sizeof b);
    return (int)(b >> 31);
}

float vdc_atan2f(float y, float x)
{
    const float pi = 3.14159265358979323846f;
    float a;
    if (x != x || y != y) {
        return x + y; /* NaN */
    }
    if (y == 0.0f) {
        a = sign_bit(x) ? pi : 0.0f;   /* atan2(+-0, x < 0 or -0) = +-pi; (+-0, x > 0 or +0) = +-0 */
    } else if (x == 0.0f) {
        a = 0.5f * pi;
    } else {
        const float ay = y < 0.0f ? -y : y, ax = x < 0.0f ? -x : x;
        a = ay <= ax ? atan_pos(ay / ax) : 0.5f * pi - atan_pos(ax / ay);
        if (x < 0.0f) {
            a = pi - a;
        }
    }
    return sign_bit(y) ? -a : a;
}

float vdc_expf(float x)
{
    float n, r, p;
    int32_t e;
    uint32_t bits;
    float scale;
    if (x != x) {
        return x;
    }
    if (x > 88.72283f) {
        const uint32_t inf = 0x7F800000u;
        float f;
        memcpy(&f, &inf, sizeof f);
        return f;
    }
    if (x < -87.33654f) {
        return 0.0f;
    }
    e = rnd_nearest_i(x * 1.44269504088896341f);
    n = (float)e;
    r = (x - n * 0.693359375f) - n * (-2.12194440e-4f);
    p = (((((1.9875691500e-4f * r + 1.3981999507e-3f) * r + 8.3334519073e-3f) * r + 4.1665795894e-2f) * r +
          1.6666665459e-1f) * r + 5.0000001201e-1f) * r * r + r + 1.0f;
    /* 2^e as a float: e in [-126, 127] for the range above, except at the very ends */
    if (e < -126) {
        p *= 5.9604644775390625e-8f; /* 2^-24, then the remaining power */
        e += 24;
    }
    bits = (uint32_t)(e + 127) << 23;
    memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}
