#include "vdc/vdc_config.h"
#include "vdc/vdc_status.h"

const char *vdc_status_str(vdc_status_t s)
{
    switch (s) {
    case VDC_OK: return "ok";
    case VDC_ERR_NULL: return "a required pointer is NULL";
    case VDC_ERR_DIM: return "a dimension is zero or above its maximum";
    case VDC_ERR_PARAM_NONFINITE: return "a parameter is NaN or Inf";
    case VDC_ERR_GAIN_NONPOSITIVE: return "a gain that must be > 0 is not";
    case VDC_ERR_GAIN_NEGATIVE: return "a gain that must be >= 0 is negative";
    case VDC_ERR_BOUNDS: return "a lower bound exceeds its upper bound, or an initial value lies outside them";
    case VDC_ERR_ROTATION: return "a rotation matrix is not orthonormal with det +1";
    case VDC_ERR_NOT_PLANAR: return "planar VDC form selected for an arm that is not planar";
    case VDC_ERR_TASK_ROWS: return "task-row selection invalid (repeated, above 5, or more rows than joints)";
    case VDC_ERR_ALPHA_BOUND: return "outer-loop alpha outside (0, bound of Eq. (66))";
    case VDC_ERR_ALGORITHM: return "algorithm switch not in " VDC_ALG_RANGE_TEXT;
    case VDC_ERR_SCHEDULE: return "reference schedule not increasing, or a segment duration <= 0";
    case VDC_ERR_DT: return "dt not finite or not in (0, dt_max]";
    case VDC_ERR_PRESET: return "the configuration needs what this build's preset left out (the spatial VDC form, or more joints, task rows or channels)";
    case VDC_ERR_INPUT_NONFINITE: return "a measurement or setpoint is NaN or Inf";
    case VDC_ERR_INPUT_RANGE: return "a measurement or setpoint is outside its configured range";
    case VDC_ERR_SINGULAR: return "a matrix that must be positive definite is not";
    case VDC_ERR_NUMERIC: return "the control law produced a non-finite value";
    case VDC_ERR_NOT_INITIALISED: return "step called before a successful init";
    case VDC_ERR_SAFETY_Q: return "safety: a joint is outside its position limits";
    case VDC_ERR_SAFETY_QD: return "safety: a joint is faster than its velocity limit";
    case VDC_ERR_SAFETY_F_INT: return "safety: the internal force is above its bound (the object could be crushed)";
    case VDC_ERR_SAFETY_F_CONTACT: return "safety: the contact force is above its bound";
    case VDC_ERR_SAFETY_PARAM: return "a safety parameter is outside its allowed range";
    case VDC_ERR_SAFETY_GAP: return "safety: the state stream stopped for longer than its allowed gap";
    case VDC_ERR_SENSOR_STUCK: return "sensor: a channel repeats its reading to the bit (stuck or frozen)";
    case VDC_ERR_SENSOR_ENCODER: return "sensor: a joint's position step disagrees with its velocity";
    case VDC_ERR_SENSOR_CONTACT: return "sensor: the contact force disagrees with the wrists' estimate";
    case VDC_ERR_PERSIST_HEADER: return "stored state: not of this build (magic, version, size or scalar)";
    case VDC_ERR_PERSIST_CRC: return "stored state: fails its CRC (torn or corrupt)";
    case VDC_ERR_PERSIST_CONFIG: return "stored state: belongs to another configuration";
    case VDC_ERR_PERSIST_RANGE: return "stored state: an estimate outside its bounds";
    default: return "unknown status";
    }
}
