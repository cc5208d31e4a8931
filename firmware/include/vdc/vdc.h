/**
 * @file vdc.h
 * @brief Umbrella header of the dualarm-vdc controller library.
 */
#ifndef VDC_H
#define VDC_H

#include "vdc_version.h"
#include "vdc_config.h"
#include "vdc_status.h"
#include "vdc_params.h"
#include "vdc_kin.h"
#include "vdc_fsep.h"
#include "vdc_link.h"
#include "vdc_joint.h"
#include "vdc_inner.h"
#include "vdc_ifc.h"
#include "vdc_outer.h"
#include "vdc_kf.h"
#include "vdc_ref.h"
#include "vdc_ctrl.h"
#include "vdc_persist.h"
#include "vdc_paper.h"
#include "vdc_fastmath.h"
#include "vdc_q.h"

/** sizeof(vdc_real): 4 in the float build, 8 in the double build. */
int vdc_real_size(void);
/** The build's preset of maximum dimensions (vdc_config.h): "spatial7" or "planar3". */
const char *vdc_preset_name(void);
/** The library's version, VDC_VERSION_STRING of the headers it was built with ("MAJOR.MINOR.PATCH"). */
const char *vdc_version(void);

#endif
