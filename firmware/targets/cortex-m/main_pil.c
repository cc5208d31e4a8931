/*
 * Processor-in-the-loop (issue #12): the controller image closes the loop
 * itself. The DBC's two CAN buses arrive as slcan text on two UARTs (UART0:
 * bus a, UART1: bus b), the plant host being the CAN host of `make hil-can`,
 * unchanged. Per cycle the image assembles the frame set with the same code as
 * the POSIX controller (can_rx.c, cantools' codec), runs the same core
 * (app.c: vdc_ctrl_step), encodes and sends the command frames, and prints
 * over semihosting the timer ticks of the control law and of the link (line
 * parsing, frame assembly, encoding; not the waits on the UART).
 *
 * The parameters come over the link at start-up (docs/targets.md): the
 * parameter file of `make hil-can` (magic, version, size, CRC) in PARAM_DATA
 * frames of 6 bytes, then PARAM_END with its length. The image answers
 * PARAM_ACK (0 accepted, 1 chunks missing, 2 file refused, 3 configuration
 * refused) and, when refused, the reason as text in PARAM_MSG frames.
 */
#include <stdint.h>
#include <string.h>

#include "app.h"
#include "can_rx.h"
#include "params_file.h"
#include "platform.h"
#include "uart_cmsdk.h"

#define ID_PARAM_DATA 0x7E0u
#define ID_PARAM_END 0x7E1u
#define ID_PARAM_ACK 0x7E2u
#define ID_PARAM_MSG 0x7E3u
#define PARAM_MAX (24u + 16384u)
#define CHUNK 6u

static const uint32_t UART_BASE[2] = {UART0_BASE, UART1_BASE};
static app_t APP;
static can_rx_t RX;
static vdc_ctrl_params_t PARAMS;
static uint8_t PBUF[PARAM_MAX];
static uint8_t PHAVE[(PARAM_MAX / CHUNK + 8u) / 8u];
static int running;
static uint32_t link_ticks;

typedef struct {
    char line[64];
    int len;
} line_t;
static line_t LINE[2];

int64_t app_clock_ns(void)
{
    return (int64_t)plat_ticks() * 40; /* SysTick on the 25 MHz clock */
}

static void send_frame(int bus, uint32_t id, const uint8_t d[8])
{
    char s[32];
    const int n = slcan_format_frame(s, id, d);
    uart_write(UART_BASE[bus], s, n);
}

static void param_reply(int code, int32_t detail, const char *msg)
{
    uint8_t d[8] = {0};
    d[0] = (uint8_t)code;
    d[1] = (uint8_t)(detail & 0xFF);
    d[2] = (uint8_t)((detail >> 8) & 0xFF);
    send_frame(0, ID_PARAM_ACK, d);
    if (msg != NULL) {
        size_t n = strlen(msg), off;
        for (off = 0; off <= n; off += 8u) {
            uint8_t t[8] = {0};
            size_t k = n + 1u - off < 8u ? n + 1u - off : 8u;
            memcpy(t, msg + off, k);
            send_frame(0, ID_PARAM_MSG, t);
        }
        plat_puts("PARAMS refused: ");
        plat_puts(msg);
        plat_puts("\n");
    }
}

static void param_end(uint32_t len)
{
    static char err[160];
    uint32_t i, chunks = (len + CHUNK - 1u) / CHUNK;
    if (len > PARAM_MAX || len < 24u) {
        param_reply(2, 0, "the parameter set's length is outside what this image takes");
        return;
    }
    for (i = 0; i < chunks; ++i) {
        if ((PHAVE[i / 8u] & (1u << (i % 8u))) == 0u) {
            param_reply(1, (int32_t)i, "chunks of the parameter set are missing");
            return;
        }
    }
    if (params_parse(PBUF, len, &PARAMS, sizeof PARAMS, (uint32_t)sizeof(vdc_real), err, sizeof err) != 0) {
        param_reply(2, 0, err);
        memset(PHAVE, 0, sizeof PHAVE);
        return;
    }
    if (app_init_params(&APP, &PARAMS, 0.001) != 0) {
        char *p = err;
        const char *what = APP.c.param_error != NULL ? APP.c.param_error : vdc_status_str((vdc_status_t)APP.init_status);
        memcpy(p, "the configuration is refused: ", 30);
        p += 30;
        while (*what != '\0' && p < err + sizeof err - 1) {
            *p++ = *what++;
        }
        *p = '\0';
        param_reply(3, APP.init_status, err);
        memset(PHAVE, 0, sizeof PHAVE);
        return;
    }
    can_rx_reset(&RX);
    link_ticks = 0u; /* the parameter transfer is not a cycle's link cost */
    running = 1;
    param_reply(0, 0, NULL);
    plat_puts("PARAMS accepted\n");
}

static void on_cycle_answer(const app_cmd_t *c, uint32_t law_ticks)
{
    uint32_t id[3];
    int bus[3], i, n;
    uint8_t d[3][8];
    char line[48], *p = line;
    const uint32_t t0 = plat_ticks();
    n = can_tx_command(c, id, bus, d);
    link_ticks += plat_ticks() - t0;
    for (i = 0; i < n; ++i) {
        send_frame(bus[i], id[i], d[i]); /* the UART's waits are not the link's cost: not counted */
    }
    *p++ = 'T';
    *p++ = ' ';
    p = plat_fmt_dec(p, (uint32_t)c->cycle);
    *p++ = ' ';
    p = plat_fmt_dec(p, law_ticks);
    *p++ = ' ';
    p = plat_fmt_dec(p, link_ticks);
    *p++ = '\n';
    *p = '\0';
    plat_puts(line);
    link_ticks = 0u;
    if (c->cycle % 1000 == 999) {
        plat_put_kv("STACK", plat_stack_used()); /* outside the counted work */
    }
}

static void on_line(int b, const char *l, int n)
{
    uint32_t id = 0;
    uint8_t d[8];
    int dlc = 0, r;
    const uint32_t t0 = plat_ticks();
    r = slcan_parse_line(l, n, &id, &dlc, d);
    if (r == 0) {
        link_ticks += plat_ticks() - t0;
        uart_putc(UART_BASE[b], '\r'); /* S8, O, C, V, ...: acknowledged */
        return;
    }
    if (r < 0) {
        APP.link.rx_bad_decode++;
        link_ticks += plat_ticks() - t0;
        return;
    }
    if (b == 0 && id == ID_PARAM_DATA && dlc == 8) {
        const uint32_t k = (uint32_t)d[0] | ((uint32_t)d[1] << 8);
        if ((k + 1u) * CHUNK <= PARAM_MAX) {
            memcpy(PBUF + k * CHUNK, d + 2, CHUNK);
            PHAVE[k / 8u] |= (uint8_t)(1u << (k % 8u));
        }
        return;
    }
    if (b == 0 && id == ID_PARAM_END && dlc == 8) {
        running = 0;
        param_end((uint32_t)d[0] | ((uint32_t)d[1] << 8) | ((uint32_t)d[2] << 16) | ((uint32_t)d[3] << 24));
        return;
    }
    if (running) {
        app_state_t s;
        if (can_rx_frame(&RX, &APP.link, b, id, d, dlc, &s)) {
            app_cmd_t c;
            uint32_t t1, t2;
            s.utime = s.cycle * APP.dt_us;
            link_ticks += plat_ticks() - t0;
            app_offer(&APP, &s);
            t1 = plat_ticks();
            r = app_run_pending(&APP, &c);
            t2 = plat_ticks();
            if (r != 0) {
                on_cycle_answer(&c, t2 - t1);
            }
            return;
        }
    }
    link_ticks += plat_ticks() - t0;
}

int main(void)
{
    int b;
    plat_init();
    plat_stack_paint();
    uart_init(UART0_BASE);
    uart_init(UART1_BASE);
    plat_puts("PIL ready\n");
    for (;;) {
        for (b = 0; b < 2; ++b) {
            uint8_t ch;
            while (uart_getc(UART_BASE[b], &ch)) {
                line_t *L = &LINE[b];
                if (ch == '\r') {
                    on_line(b, L->line, L->len);
                    L->len = 0;
                } else if (L->len < (int)sizeof L->line - 1) {
                    L->line[L->len++] = (char)ch;
                } else {
                    L->len = 0; /* over-long line: dropped */
                    APP.link.rx_bad_decode++;
                }
            }
        }
    }
}
