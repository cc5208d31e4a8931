/**
 * @file vdc_config.h
 * @brief Build-time configuration: scalar type and fixed maximum dimensions.
 *
 * The scalar type is chosen at build time:
 *   - default:            vdc_real = float   (the firmware build, Cortex-M4F)
 *   - -DVDC_REAL_DOUBLE:  vdc_real = double  (the reference build on the host)
 *   - -DVDC_REAL_Q:       vdc_real = vdc_qreal, Q31.32 fixed point in an int64_t (vdc_qreal.h: a core with
 *                         no FPU). The law's C sources are then compiled as C++, where vdc_qreal has the
 *                         arithmetic operators; C code sees a struct of the raw integer (docs/fixed-point.md).
 * Every block takes and returns vdc_real only, documents the range and unit of each signal, and
 * calls transcendental functions only through vdc_math.h.
 *
 * All arrays are fixed-size (no heap); loops are bounded by these maxima.
 */
#ifndef VDC_CONFIG_H
#define VDC_CONFIG_H

#ifndef VDC_CFFI
#include <stdint.h>
#include <stddef.h>
#endif

#if defined(VDC_REAL_Q)
#include "vdc_qreal.h"
#ifdef __cplusplus
typedef vdc_qreal vdc_real;
/** A literal as vdc_real, evaluated by the compiler (consteval): no run-time floating point. */
#define VDC_R(x) (vdc_qreal::from_raw(vdc_qreal_lit(x)))
#else
typedef vdc_qreal_c vdc_real;
#endif
#elif defined(VDC_REAL_DOUBLE)
typedef double vdc_real;
#else
typedef float vdc_real;
#endif

#ifndef VDC_R
/** Convert a literal to vdc_real. Constant-folded: no run-time double code. */
#define VDC_R(x) ((vdc_real)(x))
#endif

/** The scalar's code in parameter files and stores: its size for float (4) and double (8); the fixed-point
 *  build's 8-byte words are told apart from double's by 0x100 (264). */
#if defined(VDC_REAL_Q)
#define VDC_SCALAR_CODE 0x108u
#else
#define VDC_SCALAR_CODE ((uint32_t)sizeof(vdc_real))
#endif

/*
 * Presets: the maximum dimensions, chosen at build time. They size every array of the
 * parameters, the state and the output; loops run to the configured n, m and n_ch, never to these.
 *   - default:               two spatial arms of up to 7 joints, 6 task rows, both VDC forms
 *                            (VDC_PRESET_NAME "spatial7");
 *   - -DVDC_PRESET_PLANAR3:  the paper's board: two planar arms of 3 joints, 3 task rows (x, y, rz),
 *                            the planar VDC form only (vdc_link_init refuses the spatial form with
 *                            VDC_ERR_PRESET), 7 filter channels ("planar3").
 * The physical dimensions (VDC_TWIST_DIM, VDC_REF_DIM) are the same in every preset: wrenches and
 * twists are 6-vectors, the planar arms select their task rows from them.
 */
#if defined(VDC_PRESET_PLANAR3)
#define VDC_PRESET_NAME "planar3"
#define VDC_MAX_DOF 3        /**< joints per arm */
#define VDC_TASK_MAX 3       /**< task-space rows per arm (m) */
#define VDC_LINK_NP_MAX 4    /**< the planar form's parameters only */
#define VDC_KF_MAX_CH 7      /**< 2 arms x 3 wrench rows + contact force */
#define VDC_SPATIAL 0        /**< no spatial path: planar arms only, the planar VDC form */
#define VDC_LAW_FILTERS 0    /**< no low-pass on the law's velocities (qd_tau) or on d(t) (outer.d_tau): the paper's law */
#define VDC_SHAPING 0        /**< no steady-state start of the filter (kf.dt_steady) and no blend of the force schedule's steps (f_env_schedule.ramp): the paper's */
#define VDC_ALG5 0           /**< no algorithm 5 (the environment-scheduled outer loop, docs/algorithm5.md): the paper's four */
#else
#define VDC_PRESET_NAME "spatial7"
#define VDC_MAX_DOF 7        /**< joints per arm */
#define VDC_TASK_MAX 6       /**< task-space rows per arm (m) */
#define VDC_LINK_NP_MAX 10
#define VDC_KF_MAX_CH 13     /**< 2 arms x 6 wrench rows + contact force */
#define VDC_SPATIAL 1        /**< the generic 3-D kinematics, force separation and spatial VDC form */
#define VDC_LAW_FILTERS 1    /**< the low-passes of qd_tau and outer.d_tau (ours, docs/spatial.md) */
#define VDC_SHAPING 1        /**< the filter's steady-state start (kf.dt_steady) and the blended force schedule (f_env_schedule.ramp) (ours, docs/spatial.md) */
#define VDC_ALG5 1           /**< algorithm 5: algorithm 1 with the outer loop scheduled on an online estimate of the
                                  environment's stiffness (ours, docs/algorithm5.md) */
#endif
/** The largest algorithm switch: the paper's 1..4, and 5 where the preset has it; its range as text. */
#if VDC_ALG5
#define VDC_ALG_MAX 5
#define VDC_ALG_RANGE_TEXT "1..5"
#else
#define VDC_ALG_MAX 4
#define VDC_ALG_RANGE_TEXT "1..4"
#endif
/* The cycle's loop bounds. The planar3 preset fixes them at build time: its arms have 3 joints and 3 task
 * rows, which every block's init requires (VDC_ERR_PRESET otherwise), so a loop over them has a constant trip
 * count the compiler can plan for. Elsewhere they are the configuration's. */
#if defined(VDC_PRESET_PLANAR3)
#define VDC_FIXED_DIMS 1     /**< the inits refuse n_dof != VDC_MAX_DOF, m != VDC_TASK_MAX, n_ch != VDC_KF_MAX_CH (VDC_ERR_PRESET) */
#define VDC_N_DOF(n) (VDC_MAX_DOF)
#define VDC_N_TASK(m) (VDC_TASK_MAX)
#define VDC_N_CH(n) (VDC_KF_MAX_CH)
#else
#define VDC_FIXED_DIMS 0
#define VDC_N_DOF(n) ((int)(n))
#define VDC_N_TASK(m) ((int)(m))
#define VDC_N_CH(n) ((int)(n))
#endif
#define VDC_TWIST_DIM 6      /**< spatial twist / wrench [v; w] or [f; n] */
#define VDC_NARMS 2
#define VDC_LINK_NP_SPATIAL 10 /**< [m, m c_x, m c_y, m c_z, Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (inertia about the link frame origin) */
#define VDC_LINK_NP_PLANAR 4   /**< [m, m c_x, m c_y, Izz] (Izz about the link frame origin) */
#define VDC_JOINT_NP 4         /**< [B, k_c, k_v, c] of Eq. (14) */
#define VDC_REF_MAX_WP 8       /**< waypoints of the cycloidal trajectory */
#define VDC_REF_MAX_STEPS 16   /**< entries of a force schedule */
#define VDC_REF_DIM 3          /**< trajectory coordinates (x, y, z) [m] */

#endif /* VDC_CONFIG_H */
