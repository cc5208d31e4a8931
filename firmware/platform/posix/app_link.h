/** @file link.h  @brief Transports of the controller process. */
#ifndef VDC_APP_LINK_H
#define VDC_APP_LINK_H
#include <signal.h>

#include "app.h"
#include "param_app.h"
#include "param_rx.h"

/** The parameter path of a controller that takes its set over CAN (--device-key; param_rx.h, param_app.h). */
typedef struct {
    param_rx_t rx;
    param_app_t app;
} link_params_t;

typedef struct {
    const char *lcm_url;     /**< the states come in here */
    const char *lcm_url_out; /**< commands, DIAG and LINK go out here (NULL: lcm_url) */
    const char *lcm_rx;      /**< "liblcm" (NULL) or "direct": how the states are received */
    const char *prefix;
    const char *can_dir;     /**< directory for the CAN pseudo-terminal links (can0, can1; CAN FD: can0) */
    int can_fd;              /**< 1: one CAN FD bus with the frames of dualarm_vdc_fd.dbc (--transport canfd) */
    const char *diag_log;    /**< CAN: append DIAG and LINK to this LCM log file (NULL: none); a restarted process adds to it */
    int timeout_ms;
    int expect_spin_us;      /**< LCM direct: spin this long either side of the next state's expected arrival (0: never) */
    double idle_exit_s;      /**< 0: run until a signal */
    link_params_t *params;   /**< CAN: the parameter sets come on bus a, and the law runs only while one does (NULL:
                                  the set of --params runs from the start) */
} link_opts_t;

int link_lcm_run(app_t *a, const link_opts_t *o, volatile sig_atomic_t *stop);
int link_can_run(app_t *a, const link_opts_t *o, volatile sig_atomic_t *stop);
#endif
