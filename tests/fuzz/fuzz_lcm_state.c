/* Bytes from the network as a plant_state_t (lcm-gen's C decoder), through
 * the controller process's core, as link_lcm.c does. */
#include "app_msgs.h"
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    dualarm_plant_state_t msg;
    app_state_t s;
    app_cmd_t c;
    fuzz_app_init();
    if (dualarm_plant_state_t_decode(data, 0, (int)size, &msg) != (int)size) {
        return 0; /* rejected, as the controller does */
    }
    app_state_from_msg(&msg, &s);
    if (app_on_state(&g_app, &s, &c) != 0) {
        check_cmd(&c);
    }
    return 0;
}
