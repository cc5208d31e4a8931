/* CAN transport: arrives with the DBC (see docs/hil.md). */
#include <stdio.h>

#include "app_link.h"

int link_can_run(app_t *a, const link_opts_t *o, volatile sig_atomic_t *stop)
{
    (void)a;
    (void)o;
    (void)stop;
    fprintf(stderr, "vdc_ctrl_app: the CAN transport is not built yet\n");
    return 2;
}
