/* Bytes as slcan lines of the CAN FD link: through the FD line parser, the FD frame-set assembly
 * (length, CRC, alive, cycle, SNA) and the controller core, and the command frames back through the encoder
 * and the line formatter. (The core runs the paper's configuration: a complete set of 7 joints is refused as
 * the wrong number of joints, which is the core's check under fuzzing here.) */
#include "can_fd.h"
#include "fuzz_common.h"

static can_fd_rx_t g_rx;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t i = 0;
    fuzz_app_init();
    while (i < size) {
        char line[160];
        int len = 0;
        uint32_t id = 0;
        uint8_t d[CAN_FD_MAX_LEN];
        const int n = fuzz_next_line(data, size, &i, line, (int)sizeof line);
        if (slcan_parse_fd_line(line, n, &id, &len, d) == 1) {
            app_state_t s;
            app_cmd_t c;
            (void)can_fd_rx_repeat(&g_rx, id, d, len);
            if (can_fd_rx_frame(&g_rx, &g_app.link, id, d, len, &s) && app_on_state(&g_app, &s, &c) != 0) {
                uint32_t ids[3];
                int lens[3], k;
                uint8_t out[3][CAN_FD_MAX_LEN];
                char buf[160];
                check_cmd(&c);
                for (k = 0; k < can_fd_tx_command(&c, ids, lens, out); ++k) {
                    if (slcan_format_fd_frame(buf, ids[k], out[k], lens[k]) < 0) abort();
                }
            }
        }
    }
    return 0;
}
