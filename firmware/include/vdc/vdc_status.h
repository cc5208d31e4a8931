/**
 * @file vdc_status.h
 * @brief Status codes (one per failure, as in ODrive) and warning flags.
 *
 * A status is either VDC_OK or an error: errors are negative and each names
 * exactly one failure. Non-fatal conditions (damped least squares in use,
 * torque saturation, integrator clamp, ...) are reported as bits in a
 * separate flags word so that they never hide an error.
 */
#ifndef VDC_STATUS_H
#define VDC_STATUS_H

typedef enum {
    VDC_OK = 0,
    /* configuration errors (returned by *_init) */
    VDC_ERR_NULL = -1,               /**< a required pointer is NULL */
    VDC_ERR_DIM = -2,                /**< a dimension is 0 or above its maximum */
    VDC_ERR_PARAM_NONFINITE = -3,    /**< a parameter is NaN or Inf */
    VDC_ERR_GAIN_NONPOSITIVE = -4,   /**< a gain that must be > 0 is not */
    VDC_ERR_GAIN_NEGATIVE = -5,      /**< a gain that must be >= 0 is negative */
    VDC_ERR_BOUNDS = -6,             /**< a lower bound exceeds its upper bound, or an initial value lies outside */
    VDC_ERR_ROTATION = -7,           /**< a rotation matrix is not orthonormal with det +1 */
    VDC_ERR_NOT_PLANAR = -8,         /**< planar form selected for an arm that is not planar */
    VDC_ERR_TASK_ROWS = -9,          /**< task-row selection invalid (repeated, > 5, or m > n) */
    VDC_ERR_ALPHA_BOUND = -10,       /**< outer-loop alpha violates the Routh bound of Eq. (66) */
    VDC_ERR_ALGORITHM = -11,         /**< algorithm switch not in 1..4 */
    VDC_ERR_SCHEDULE = -12,          /**< reference schedule times not increasing, or empty */
    VDC_ERR_DT = -13,                /**< dt not finite or not in (0, dt_max] */
    VDC_ERR_PRESET = -14,            /**< the configuration needs what this build's preset left out (vdc_config.h) */
    /* run-time errors (returned by *_step and the cycle) */
    VDC_ERR_INPUT_NONFINITE = -20,   /**< a measurement or setpoint is NaN or Inf */
    VDC_ERR_INPUT_RANGE = -21,       /**< a measurement or setpoint is outside its configured range */
    VDC_ERR_SINGULAR = -22,          /**< a matrix that must be SPD is not (numerically) */
    VDC_ERR_NUMERIC = -23,           /**< the control law produced a non-finite value */
    VDC_ERR_NOT_INITIALISED = -24,   /**< step called before a successful init */
    VDC_ERR_SAFETY_Q = -30,          /**< safety monitor: a joint outside its position limits (bad_index: VDC_IDX_Q + ...) */
    VDC_ERR_SAFETY_QD = -31,         /**< safety monitor: a joint faster than its velocity limit (VDC_IDX_QD + ...) */
    VDC_ERR_SAFETY_F_INT = -32,      /**< safety monitor: filtered internal force above its bound (bad_index: arm) */
    VDC_ERR_SAFETY_F_CONTACT = -33,  /**< safety monitor: filtered contact force above its bound */
    VDC_ERR_SAFETY_PARAM = -34,      /**< a safety parameter outside its range (vdc_ctrl_param_error names it) */
    VDC_ERR_SAFETY_GAP = -35,        /**< the state stream had a gap longer than safety.gap_stop_cycles (bad_index: periods lost) */
    VDC_ERR_SENSOR_STUCK = -36,      /**< a sensor channel repeated its reading to the bit for safety.stuck_cycles (bad_index: VDC_IDX_WRENCH + ..., VDC_IDX_CONTACT) */
    VDC_ERR_SENSOR_ENCODER = -37,    /**< a joint's position step disagrees with its velocity (bad_index: VDC_IDX_Q + ...) */
    VDC_ERR_SENSOR_CONTACT = -38,    /**< the contact sensor disagrees with the wrists' estimate of the contact force, degraded mode off (bad_index: VDC_IDX_CONTACT) */
    /* persistent state (vdc_persist.h) */
    VDC_ERR_PERSIST_HEADER = -40,    /**< a stored slot is not one of this build (magic, version, size, scalar) */
    VDC_ERR_PERSIST_CRC = -41,       /**< a stored slot fails its CRC (torn by a reset in mid-write, or corrupt) */
    VDC_ERR_PERSIST_CONFIG = -42,    /**< a stored slot belongs to another configuration */
    VDC_ERR_PERSIST_RANGE = -43      /**< a stored estimate lies outside its projection bounds */
} vdc_status_t;

/* warning flags (bit mask), reported next to a status; an enum so that bindings see them */
typedef enum {
    VDC_FLAG_DLS_A = 0x0001, /**< arm a inverted with damped least squares (near singular) */
    VDC_FLAG_DLS_B = 0x0002, /**< arm b inverted with damped least squares */
    VDC_FLAG_TORQUE_SAT = 0x0004, /**< at least one torque saturated at its limit */
    VDC_FLAG_IFC_WINDUP = 0x0008, /**< internal-force integrator clamped (anti-windup) */
    VDC_FLAG_INNER_CLAMP = 0x0010, /**< inner-loop offset clamped at its limit */
    VDC_FLAG_OUTER_CLAMP = 0x0020, /**< outer-loop offset clamped at its limit */
    VDC_FLAG_THETA_CLAMP = 0x0040, /**< an adapted parameter sits at its projection bound */
    VDC_FLAG_SAFE_STATE = 0x0080, /**< output is the safe ramp-down, not the control law */
    VDC_FLAG_IN_CONTACT = 0x0100, /**< filtered contact force above the contact threshold */
    VDC_FLAG_RATE_LIMIT = 0x0200, /**< at least one torque limited by the torque-rate limit */
    VDC_FLAG_SAFETY = 0x0400,     /**< the safety monitor holds the safe state (latched violation) */
    VDC_FLAG_CONTROLLED_STOP = 0x0800, /**< a controlled stop: the law holds the object lifted off the surface (or returns from there) */
    VDC_FLAG_DEGRADED = 0x1000,   /**< degraded mode: the contact sensor was found implausible; the outer loop runs on the wrists' estimate */
    VDC_FLAG_RESYNC = 0x2000,     /**< after a gap or a stop: the output blends from the held torque to the law's */
    VDC_FLAG_GATED = 0x4000,      /**< the force filter's innovation gate did not take a sample this cycle (kf.gate: a spike) */
} vdc_flag_t;

/** A short constant English description of a status code. */
const char *vdc_status_str(vdc_status_t s);

#endif /* VDC_STATUS_H */
