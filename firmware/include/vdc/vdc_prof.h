/**
 * @file vdc_prof.h
 * @brief Optional per-block profiling of the control cycle. Compiled out
 *        unless VDC_PROFILE is defined; then the platform provides
 *        vdc_prof_mark(), called at the end of each block (the time since
 *        the previous mark belongs to that block). Used by the Cortex-M
 *        timing images (firmware/targets/cortex-m); the production build
 *        contains no trace of it.
 */
#ifndef VDC_PROF_H
#define VDC_PROF_H

typedef enum {
    VDC_PROF_BEGIN = 0,  /**< entry of vdc_ctrl_step: starts the clock */
    VDC_PROF_CHECK,      /**< input validation and the internal reference */
    VDC_PROF_KIN,        /**< kinematics of both arms (1)-(9) */
    VDC_PROF_KF,         /**< Kalman filter of the wrenches and the contact force */
    VDC_PROF_FSEP,       /**< object pose, object Jacobians, force separation (16)-(19) */
    VDC_PROF_OUTER,      /**< outer loop (30)-(33) */
    VDC_PROF_INNER,      /**< inner loop (23)-(25) */
    VDC_PROF_REF_A,      /**< arm a: desired motion, required velocity, (26)-(27) */
    VDC_PROF_VDC_A,      /**< arm a: VDC link and joint dynamics */
    VDC_PROF_REF_B,
    VDC_PROF_VDC_B,
    VDC_PROF_IFC_OUT,    /**< internal-force PI (28), torque sum, guard, saturation, diagnostics */
    VDC_PROF_N
} vdc_prof_block_t;

#ifdef VDC_PROFILE
void vdc_prof_mark(int block);
#define VDC_PROF(b) vdc_prof_mark((int)(b))
#else
#define VDC_PROF(b) ((void)0)
#endif

#endif
