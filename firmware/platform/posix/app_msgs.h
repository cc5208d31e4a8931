/** @file app_msgs.h  @brief Between the app's structs and the lcm-gen C types (wire format). */
#ifndef VDC_APP_MSGS_H
#define VDC_APP_MSGS_H
#include "app.h"
#include "dualarm_command_t.h"
#include "dualarm_diagnostics_t.h"
#include "dualarm_link_status_t.h"
#include "dualarm_plant_state_t.h"

void app_state_from_msg(const dualarm_plant_state_t *msg, app_state_t *s);
void app_cmd_to_msg(const app_cmd_t *c, dualarm_command_t *msg);
void app_diag_to_msg(const app_t *a, int64_t cycle, dualarm_diagnostics_t *msg);
void app_link_to_msg(const app_t *a, dualarm_link_status_t *msg);
#endif
