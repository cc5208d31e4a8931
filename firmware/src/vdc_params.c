/* The table of the range-checked parameters (vdc_params.def) and its one checker (vdc_params.h). */
#include <stddef.h>
#include <string.h>

#include "vdc/vdc_ctrl.h"
#include "vdc/vdc_params.h"
#include "vdc_linalg.h"

/* the struct of each block */
#define VDC_PT_ARM vdc_arm_params_t
#define VDC_PT_LINK vdc_link_params_t
#define VDC_PT_JOINT vdc_joint_params_t
#define VDC_PT_INNER vdc_inner_params_t
#define VDC_PT_IFC vdc_ifc_params_t
#define VDC_PT_OUTER vdc_outer_params_t
#define VDC_PT_KF vdc_kf_params_t
#define VDC_PT_CTRL vdc_ctrl_params_t
/* the bytes between rows: 0 for one row, else the size of the field's first element */
#define VDC_PSTRIDE_S(T, f) 0u
/* (a member designator cannot be parenthesized: T and f stand bare in offsetof) */
#define VDC_PSTRIDE_A(T, f) ((uint16_t)(offsetof(T, f[1]) - offsetof(T, f[0]))) /* NOLINT(bugprone-macro-parentheses) */
#define VDC_PSTRIDE_N(T, f) ((uint16_t)(offsetof(T, f[1]) - offsetof(T, f[0]))) /* NOLINT(bugprone-macro-parentheses) */
/* the .def's bound tokens */
#define CC 0u
#define OC VDC_PF_LO_OPEN
#define CO VDC_PF_HI_OPEN
#define OO (VDC_PF_LO_OPEN | VDC_PF_HI_OPEN)
#define LF VDC_PF_LF
#define HF VDC_PF_HF
#define HA VDC_PF_HA
#if VDC_PARAM_NAMES
#define VDC_PNAME(name) name,
#else
#define VDC_PNAME(name)
#endif
#define VDC_PARAM(block, name, type, field, rows, cols, lo, hi, bounds, lo_field, hi_field, status, cond, unit, \
                  eq, doc, dflt, key)                                                                             \
    {VDC_PNAME(name)(uint16_t)offsetof(VDC_PT_##block, field),                                                             \
     VDC_PSTRIDE_##rows(VDC_PT_##block, field), (uint16_t)offsetof(VDC_PT_##block, lo_field),                     \
     (uint16_t)offsetof(VDC_PT_##block, hi_field), (uint8_t)VDC_PB_##block, (uint8_t)VDC_PTY_##type,              \
     (uint8_t)VDC_PD_##rows, (uint8_t)VDC_PD_##cols, bounds, (uint8_t)VDC_PC_##cond,                   \
     (int16_t)VDC_ERR_##status, VDC_R(lo), VDC_R(hi)},

static const vdc_param_t TABLE[] = {
#include "vdc_params.def"
};
#undef VDC_PARAM

#ifdef VDC_PARAM_DOCS
/* the .def's defaults: DF(v) one value for every element, PER element by element (vdc_paper.c) */
#define DF(v) 1u, (double)(v)
#define PER 0u, 0.0
#define VDC_PARAM(block, name, type, field, rows, cols, lo, hi, bounds, lo_field, hi_field, status, cond, unit, \
                  eq, doc, dflt, key)                                                                             \
    {unit, eq, doc, key, dflt},
const vdc_param_doc_t *vdc_param_docs(void)
{
    static const vdc_param_doc_t DOCS[] = {
#include "vdc_params.def"
    };
    return DOCS;
}
#else
const vdc_param_doc_t *vdc_param_docs(void)
{
    return NULL; /* the images keep the names only */
}
#endif

enum { TABLE_N = sizeof TABLE / sizeof TABLE[0] };

const vdc_param_t *vdc_param_table(int *count)
{
    if (count != NULL) {
        *count = TABLE_N;
    }
    return TABLE;
}

static int extent(uint8_t dim, const vdc_param_dims_t *d, int row)
{
    switch (dim) {
    case VDC_PD_S: return 1;
    case VDC_PD_A: return VDC_NARMS;
    case VDC_PD_N: return (int)d->n[row];
    case VDC_PD_M: return (int)d->m;
    case VDC_PD_P: return (int)d->np;
    case VDC_PD_C: return (int)d->nch;
    default: return (int)dim;
    }
}

static vdc_real value_at(const uint8_t *p, uint8_t type)
{
    if (type == (uint8_t)VDC_PTY_U8) {
        return (vdc_real)*p;
    }
    if (type == (uint8_t)VDC_PTY_U32) {
        uint32_t u;
        memcpy(&u, p, sizeof u);
        return (vdc_real)u;
    }
    {
        vdc_real v;
        memcpy(&v, p, sizeof v);
        return v;
    }
}

static int applies(const vdc_param_t *e, const void *base)
{
    if (e->cond == (uint8_t)VDC_PC_ADAPT) {
        return ((const vdc_outer_params_t *)base)->adapt_psi != 0u;
    }
    if (e->cond == (uint8_t)VDC_PC_SAFETY) {
        return ((const vdc_ctrl_params_t *)base)->safety.enabled != 0u;
    }
#if VDC_ALG5
    if (e->cond == (uint8_t)VDC_PC_ENV) {
        return ((const vdc_outer_params_t *)base)->env_adapt != 0u;
    }
#endif
    return 1;
}

vdc_status_t vdc_param_check(vdc_param_block_t block, const void *base, const vdc_param_dims_t *d,
                             vdc_param_err_t *err)
{
    const uint8_t *b = (const uint8_t *)base;
    int k;
    for (k = 0; k < TABLE_N; ++k) {
        const vdc_param_t *e = &TABLE[k];
        const size_t size = e->type == (uint8_t)VDC_PTY_R ? sizeof(vdc_real) : (e->type == (uint8_t)VDC_PTY_U8 ? 1u : 4u);
        vdc_real hi_a = VDC_R(0.0);
        int r, j, rows;
        if (e->block != (uint8_t)block || !applies(e, base)) {
            continue;
        }
        if ((e->flags & VDC_PF_HA) != 0u) {
            hi_a = vdc_outer_alpha_bound((const vdc_outer_params_t *)base);
        }
        rows = extent(e->rows, d, 0);
        for (r = 0; r < rows; ++r) {
            const int cols = extent(e->cols, d, r);
            for (j = 0; j < cols; ++j) {
                const size_t at = (size_t)r * e->row_stride + (size_t)j * size; /* the element's offset in the field */
                const vdc_real v = value_at(&b[e->offset + at], e->type);
                const vdc_real lo = (e->flags & VDC_PF_LF) != 0u ? value_at(&b[e->lo_offset + at], e->type) : e->lo;
                const vdc_real hi = (e->flags & VDC_PF_HF) != 0u ? value_at(&b[e->hi_offset + at], e->type)
                                                                 : ((e->flags & VDC_PF_HA) != 0u ? hi_a : e->hi);
                if (!vdc_isfinite(v) || !((e->flags & VDC_PF_LO_OPEN) != 0u ? (v > lo) : (v >= lo)) ||
                    !((e->flags & VDC_PF_HI_OPEN) != 0u ? (v < hi) : (v <= hi))) {
                    if (err != NULL) {
#if VDC_PARAM_NAMES
                        err->name = e->name;
#else
                        err->name = NULL;
#endif
                        err->index = (int16_t)k;
                        err->lo = lo;
                        err->hi = hi;
                    }
                    return vdc_isfinite(v) ? (vdc_status_t)e->status : VDC_ERR_PARAM_NONFINITE;
                }
            }
        }
    }
    return VDC_OK;
}
