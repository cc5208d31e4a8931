/* Bytes as slcan lines from either bus (first byte of each line: the bus),
 * through the slcan parser, the frame-set assembly (CRC, alive, SNA) and
 * the controller core, and the command frames back through the encoder. */
#include "can_rx.h"
#include "fuzz_common.h"

static can_rx_t g_rx;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t i = 0;
    fuzz_app_init();
    while (i < size) {
        char line[64];
        const int bus = data[i++] & 1;
        int dlc = 0;
        uint32_t id = 0;
        uint8_t d[8];
        const int n = fuzz_next_line(data, size, &i, line, (int)sizeof line);
        if (slcan_parse_line(line, n, &id, &dlc, d) == 1) {
            app_state_t s;
            app_cmd_t c;
            if (can_rx_frame(&g_rx, &g_app.link, bus, id, d, dlc, &s) && app_on_state(&g_app, &s, &c) != 0) {
                uint32_t ids[3];
                int buses[3];
                uint8_t out[3][8];
                check_cmd(&c);
                (void)can_tx_command(&c, ids, buses, out);
            }
        }
    }
    return 0;
}
