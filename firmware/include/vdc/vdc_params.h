/**
 * @file vdc_params.h
 * @brief The table of the range-checked parameters (firmware/src/vdc_params.def) and its one checker.
 *
 * Each entry names a field of one block's parameter struct, its shape, unit, range and equation, and
 * the status its block's init returns when a value lies outside. Every block's init checks its ranges
 * with vdc_param_check on its own block; vdc_ctrl_init runs the same checks over the whole
 * configuration and names the first parameter outside (vdc_ctrl_t.param_error, param_lo, param_hi).
 * The host reads the table through vdc_param_table() (docs/parameters.md is generated from it).
 */
#ifndef VDC_PARAMS_H
#define VDC_PARAMS_H

#include "vdc_config.h"
#include "vdc_status.h"

/** The struct an entry's field belongs to. */
typedef enum {
    VDC_PB_ARM = 0,   /**< vdc_arm_params_t (per arm) */
    VDC_PB_LINK = 1,  /**< vdc_link_params_t (per arm) */
    VDC_PB_JOINT = 2, /**< vdc_joint_params_t (per arm) */
    VDC_PB_INNER = 3, /**< vdc_inner_params_t */
    VDC_PB_IFC = 4,   /**< vdc_ifc_params_t */
    VDC_PB_OUTER = 5, /**< vdc_outer_params_t */
    VDC_PB_KF = 6,    /**< vdc_kf_params_t */
    VDC_PB_CTRL = 7,  /**< vdc_ctrl_params_t (the cycle's own fields and the safety monitor's) */
    VDC_PB_COUNT = 8
} vdc_param_block_t;

/** The extent of an index: fixed, or from the configuration. */
typedef enum {
    VDC_PD_S = 0,  /**< rows only: a scalar field or a one-index array (one row) */
    VDC_PD_1 = 1,
    VDC_PD_3 = 3,
    VDC_PD_4 = 4,  /**< VDC_JOINT_NP */
    VDC_PD_6 = 6,  /**< VDC_TWIST_DIM */
    VDC_PD_A = 16, /**< the arms (VDC_NARMS) */
    VDC_PD_N = 17, /**< the joints of the arm (of the row's arm when the rows are the arms) */
    VDC_PD_M = 18, /**< the task rows */
    VDC_PD_P = 19, /**< the link form's parameters (vdc_link_nparam) */
    VDC_PD_C = 20  /**< the filter's channels */
} vdc_param_dim_t;

typedef enum { VDC_PTY_R = 0, VDC_PTY_U8 = 1, VDC_PTY_U32 = 2 } vdc_param_type_t;

enum {
    VDC_PF_LO_OPEN = 1u, /**< v > lo (else v >= lo) */
    VDC_PF_HI_OPEN = 2u, /**< v < hi (else v <= hi) */
    VDC_PF_LF = 4u,      /**< lo is lo_offset's element of the same index */
    VDC_PF_HF = 8u,      /**< hi is hi_offset's element of the same index */
    VDC_PF_HA = 16u      /**< hi is the Routh bound of Eq. (66) (the outer block) */
};

typedef enum {
    VDC_PC_ALWAYS = 0,
    VDC_PC_ADAPT = 1,  /**< only when the outer block adapts psi (adapt_psi != 0) */
    VDC_PC_SAFETY = 2, /**< only when the safety monitor is on (safety.enabled != 0) */
    VDC_PC_ENV = 3     /**< only with algorithm 5 (the outer block's env_adapt != 0; presets with VDC_ALG5) */
} vdc_param_cond_t;

/** One entry of the table. */
/* VDC_NO_PARAM_NAMES (a build option, the target images' default): the table carries no names, which saves
 * the flash of their strings; a refusal then names its entry by index (vdc_ctrl_t.param_index), which
 * the host turns into the name with its own copy of the same table (host/dualarm_vdc/core/params.py). */
#ifndef VDC_NO_PARAM_NAMES
#define VDC_PARAM_NAMES 1
#else
#define VDC_PARAM_NAMES 0
#endif

typedef struct {
#if VDC_PARAM_NAMES
    const char *name;        /**< e.g. "outer.H" (what param_error gives) */
#endif
    uint16_t offset;         /**< of element [0][0] in the block's struct [bytes] */
    uint16_t row_stride;     /**< between rows [bytes] (0: one row) */
    uint16_t lo_offset;      /**< VDC_PF_LF: the lower bound's field */
    uint16_t hi_offset;      /**< VDC_PF_HF: the upper bound's field */
    uint8_t block;           /**< vdc_param_block_t */
    uint8_t type;            /**< vdc_param_type_t */
    uint8_t rows, cols;      /**< vdc_param_dim_t */
    uint8_t flags;           /**< VDC_PF_* */
    uint8_t cond;            /**< vdc_param_cond_t */
    int16_t status;          /**< vdc_status_t returned when a value lies outside (NaN, Inf: PARAM_NONFINITE) */
    vdc_real lo, hi;         /**< the constant bounds */
} vdc_param_t;

/** The configuration's extents for one check: joints of each arm (a per-arm block: n[0]), task rows,
 *  link parameters, filter channels. */
typedef struct {
    uint8_t n[VDC_NARMS];
    uint8_t m, np, nch;
} vdc_param_dims_t;

/** What vdc_param_check found outside: the entry (its index in the table; its name, NULL in a build
 *  without names) and the bounds that applied. */
typedef struct {
    const char *name;
    vdc_real lo, hi;
    int16_t index;
} vdc_param_err_t;

/** An entry's documentation (vdc_param_docs(), the same order as the table). */
typedef struct {
    const char *unit;
    const char *eq;          /**< the paper's equation, or "-" */
    const char *doc;
    const char *key;         /**< the scenario file's key, "~keys" (computed from them) or "" (vdc_params.def) */
    uint8_t has_default;     /**< 1: every checked element defaults to dflt; 0: element by element (vdc_paper.c) */
    double dflt;             /**< the default of vdc_paper_defaults (has_default) */
} vdc_param_doc_t;

/** The table and its length. */
const vdc_param_t *vdc_param_table(int *count);
/** The entries' units, equations and descriptions; NULL in a build without VDC_PARAM_DOCS (the target
 *  images keep the names only: 12 bytes an entry less flash). */
const vdc_param_doc_t *vdc_param_docs(void);
/**
 * Check every entry of `block` on the struct at `base`, in the table's order, over the extents `d`.
 * Returns VDC_OK, or the first violation's status with `err` (may be NULL) naming it.
 */
vdc_status_t vdc_param_check(vdc_param_block_t block, const void *base, const vdc_param_dims_t *d,
                             vdc_param_err_t *err);

#endif /* VDC_PARAMS_H */
