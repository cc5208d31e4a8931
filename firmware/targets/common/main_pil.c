/*
 * Processor-in-the-loop: the controller image closes the loop
 * itself. The DBC's two CAN buses arrive as slcan text on two byte links
 * (pil_link.h: the CMSDK UARTs on MPS2, USART1/USART2 on the STM32F405), the
 * plant host being the CAN host of `make hil-can`,
 * unchanged. Per cycle the image assembles the frame set with the same code as
 * the POSIX controller (can_rx.c, cantools' codec), runs the same core
 * (app.c: vdc_ctrl_step), encodes and sends the command frames, and prints
 * on its console the timer ticks of the control law and of the link (line
 * parsing, frame assembly, encoding; not the waits on the UART):
 * "T cycle law link resent", where resent is the link's work on re-sent
 * frame sets of the cycle answered before (the host's retries), kept apart.
 *
 * With PIL_DIAG (the QEMU builds), each answered cycle also writes the
 * controller's DIAG and LINK messages, encoded by lcm-gen's C code exactly as
 * the POSIX controller logs them, to the host file pil_diag.bin over
 * semihosting, outside the counted work: records of [kind 'D' or 'L', 0,
 * length u16 LE, the encoded message].
 *
 * The parameters come over the link (docs/targets.md, param_rx.h): a
 * maintenance request (PARAM_MAINT), granted only before any set runs or
 * with the outputs in a stop and the arms at rest; then the signed set
 * (header, the parameter file of `make hil-can`, HMAC-SHA256 tag under the
 * device key of the .device_key section) in PARAM_DATA frames of 6 bytes,
 * then PARAM_END with its length. The image answers PARAM_ACK (param_rx.h:
 * prx_code_t) and, when refused, the reason as text in PARAM_MSG frames.
 * Any PARAM_* frame outside maintenance is refused and counted; it never
 * stops the law.
 *
 * The board's record store (board_store.h, flash_store.h) keeps the accepted
 * signed set and the learnt state (vdc_persist.h) across a reset, written at
 * safe points only: an accepted set before its PARAM_ACK (in maintenance, the
 * law not yet running), the learnt state once in each stop with the arms at
 * rest. At boot the newest valid record's set is checked under the device key
 * again (param_rx_boot) and run, its version becomes the accepted one, and
 * its learnt state is restored when it belongs to that set
 * (vdc_persist_check): the board is ready without a host. The console says
 * what happened: "STORE empty", "BOOT set version N", "BOOT refused: why",
 * "STATE restored" or "STATE refused status", and per save
 * "SAVE begin set|state" then "SAVE set|state ok|failed bytes ns wait_ns"
 * (wait_ns: the flash's own operation times within ns).
 */
#include <stdint.h>
#include <string.h>

#include "app.h"
#include "board_store.h"
#include "can_rx.h"
#include "le32.h"
#include "param_app.h"
#include "param_rx.h"
#include "params_file.h"
#include "pil_link.h"
#include "platform.h"
#include "vdc/vdc_persist.h"
#ifdef PIL_DIAG
#include "app_msgs.h"
#endif

/* the device key, provisioned at flash time into its own section (docs/targets.md: board.py provision):
 * erased flash (all 0xFF) as built, which is no key (the image then takes no parameter set) */
typedef struct {
    uint32_t magic; /* DEVICE_KEY_MAGIC when provisioned */
    uint32_t len;   /* bytes of key */
    uint8_t key[PRX_KEY_MAX];
} device_key_t;
#define DEVICE_KEY_MAGIC 0x3159454Bu /* "KEY1" */
#define FF8 0xFFu, 0xFFu, 0xFFu, 0xFFu, 0xFFu, 0xFFu, 0xFFu, 0xFFu
__attribute__((section(".device_key"), used)) const volatile device_key_t DEVICE_KEY = {
    0xFFFFFFFFu, 0xFFFFFFFFu, {FF8, FF8, FF8, FF8, FF8, FF8, FF8, FF8}};

static app_t APP;
static app_t APP_CHECK; /* a set is initialised here first, so that a refused one leaves the running set as it was */
static can_rx_t RX;
static vdc_ctrl_params_t PARAMS;
static param_rx_t PRX;
static param_app_t PA; /* when the law may stop for a set (param_app.h), and whether a set runs */
static uint32_t link_ticks;   /* this cycle's link work, since the last answer */
/* The link's work on the copies a retrying host sends (the lockstep host re-sends a state while it waits:
 * how often depends on the host's timing, not on the image): frames of the set completed last and second
 * copies within a set (can_rx_repeat), and the answers to re-sent states. Counted apart, so that a cycle's
 * link cost is that of its own frame set. */
static uint32_t resent_ticks;

/* the record: set length, the signed set, state length, the learnt state (board_store.h) */
static flash_store_t STORE;
static uint32_t REC_WORDS[(8u + PRX_MAX + sizeof(vdc_persist_slot_t) + 3u) / 4u];
#define REC ((uint8_t *)REC_WORDS)
static uint32_t rec_set_len; /* 0: no set kept */
static vdc_persist_slot_t SLOT;
static int state_kept_in_this_stop;

#ifndef PIL_LINK_CAN
typedef struct {
    char line[64];
    int len;
} line_t;
static line_t LINE[2];
#endif

int64_t app_clock_ns(void)
{
    return plat_ns();
}

static void send_frame(int bus, uint32_t id, const uint8_t d[8])
{
#ifdef PIL_LINK_CAN
    (void)link_send_frame(bus, id, d);
#else
    char s[32];
    const int n = slcan_format_frame(s, id, d);
    link_write(bus, s, n);
#endif
}

static void param_reply(const prx_reply_t *r)
{
    uint32_t id[PAPP_REPLY_FRAMES];
    uint8_t d[PAPP_REPLY_FRAMES][8];
    const int n = param_app_reply(r, id, d, PAPP_REPLY_FRAMES);
    int i;
    for (i = 0; i < n; ++i) {
        send_frame(0, id[i], d[i]);
    }
    if (r->msg != NULL) {
        plat_puts("PARAMS refused: ");
        plat_puts(r->msg);
        plat_puts("\n");
    }
}

/* the record as it stands (the kept set, and the learnt state when with_state) into the store */
static int save_record(const char *what, int with_state)
{
    char line[80], *p = line;
    const uint32_t state_len = with_state ? (uint32_t)sizeof SLOT : 0u;
    const uint32_t len = 8u + rec_set_len + state_len;
    int64_t t0, ns;
    int st;
    le32_put(REC + 4u + rec_set_len, state_len);
    if (with_state) {
        memcpy(REC + 8u + rec_set_len, &SLOT, sizeof SLOT);
    }
    plat_puts("SAVE begin ");
    plat_puts(what);
    plat_puts("\n");
    (void)board_store_wait_ns();
    t0 = plat_ns();
    st = flash_store_save(&STORE, REC, len);
    ns = plat_ns() - t0;
    memcpy(p, "SAVE ", 5);
    p += 5;
    while (*what != '\0') {
        *p++ = *what++;
    }
    memcpy(p, st == FS_OK ? " ok " : " failed ", st == FS_OK ? 4u : 8u);
    p += st == FS_OK ? 4 : 8;
    p = plat_fmt_dec(p, len);
    *p++ = ' ';
    p = plat_fmt_dec(p, (uint32_t)ns);
    *p++ = ' ';
    p = plat_fmt_dec(p, (uint32_t)board_store_wait_ns());
    *p++ = '\n';
    *p = '\0';
    plat_puts(line);
    return st;
}

/* prx_store_fn: the accepted set kept, with no learnt state (the state before belongs to the set before) */
static void keep_set(void *ctx, const uint8_t *set, uint32_t len, uint32_t version)
{
    (void)ctx;
    (void)version;
    le32_put(REC, len);
    memcpy(REC + 4u, set, len);
    rec_set_len = len;
    state_kept_in_this_stop = 0;
    (void)save_record("set", 0);
}

/* the learnt state kept once in each stop with the arms at rest (the outputs hold: a save's stall is safe) */
static void keep_state_at_rest(void)
{
    const int in_stop = PA.running && (APP.last_cmd.flags & (int32_t)PAPP_STOP_FLAGS) != 0;
    if (!in_stop) {
        state_kept_in_this_stop = 0;
        return;
    }
    if (state_kept_in_this_stop || !param_app_stopped_at_rest(&PA) || rec_set_len == 0u) {
        return;
    }
    state_kept_in_this_stop = 1;
    APP.persist_seq++;
    vdc_persist_capture(&APP.p, &APP.c, APP.persist_seq, &SLOT);
    (void)save_record("state", 1);
}

/* prx_apply_fn: a set whose tag and version were checked, run by param_app_apply; then a new run's link */
static int apply_set(void *ctx, const uint8_t *file, uint32_t len, int32_t *detail, char *err, size_t err_len)
{
    const int r = param_app_apply(ctx, file, len, detail, err, err_len);
    if (r == 0) {
        can_rx_reset(&RX);
        link_ticks = 0u; /* the parameter transfer is not a cycle's link cost */
        resent_ticks = 0u;
    }
    return r;
}

/* the newest valid record's set run (its tag checked again), and its learnt state restored when it belongs */
static void boot_from_store(void)
{
    uint32_t len = 0u, seq = 0u, set_len, state_len = 0u;
    prx_reply_t o;
    const int r = flash_store_load(&STORE, REC, (uint32_t)sizeof REC_WORDS, &len, &seq);
    if (r == FS_NONE) {
        plat_puts("STORE empty\n");
        return;
    }
    set_len = r == FS_OK && len >= 8u ? le32_get(REC) : 0u;
    if (r != FS_OK || set_len > len - 8u || (state_len = le32_get(REC + 4u + set_len)) != len - 8u - set_len) {
        plat_puts("BOOT refused: the store's record is not a set and a state of this image\n");
        return;
    }
    if (param_rx_boot(&PRX, REC + 4u, set_len, &o) != 0) {
        plat_puts("BOOT refused: ");
        plat_puts(o.msg != NULL ? o.msg : "?");
        plat_puts("\n");
        return;
    }
    rec_set_len = set_len;
    plat_put_kv("BOOT set version", PRX.version);
    if (state_len == (uint32_t)sizeof SLOT) {
        vdc_status_t st;
        memcpy(&SLOT, REC + 8u + set_len, sizeof SLOT);
        st = vdc_persist_restore(&APP.p, &APP.c, &SLOT);
        if (st == VDC_OK) {
            APP.persist_seq = SLOT.seq;
            plat_puts("STATE restored\n");
        } else {
            plat_put_kv("STATE refused", (uint32_t)-(int32_t)st);
        }
    }
}

#ifdef PIL_DIAG
static int diag_fd = -1;

static uint32_t put_record(uint8_t *p, char kind, int n)
{
    p[0] = (uint8_t)kind;
    p[1] = 0u;
    p[2] = (uint8_t)(n & 0xFF);
    p[3] = (uint8_t)((n >> 8) & 0xFF);
    return 4u + (uint32_t)n;
}

/* DIAG and LINK of this cycle, as the POSIX controller logs them (link_can.c: write_diag) */
static void write_diag(int64_t cycle)
{
    static uint8_t buf[8192];
    static dualarm_diagnostics_t dm;
    dualarm_link_status_t ls;
    uint32_t len = 0u;
    int n;
    if (diag_fd < 0) {
        return;
    }
    app_diag_to_msg(&APP, cycle, &dm);
    n = dualarm_diagnostics_t_encode(buf + 4, 0, (int)sizeof buf - 4, &dm);
    if (n > 0) {
        len += put_record(buf, 'D', n);
    }
    app_link_to_msg(&APP, &ls);
    ls.utime = cycle * APP.dt_us;
    n = dualarm_link_status_t_encode(buf + len + 4u, 0, (int)(sizeof buf - len - 4u), &ls);
    if (n > 0) {
        len += put_record(buf + len, 'L', n);
    }
    if (plat_diag_write(diag_fd, buf, len) != 0) {
        plat_puts("DIAG write failed\n");
        diag_fd = -1;
    }
}
#endif

static void on_cycle_answer(const app_cmd_t *c, uint32_t law_ticks, int with_diag)
{
    uint32_t id[3];
    int bus[3], i, n;
    uint8_t d[3][8];
    char line[48], *p = line;
    const uint32_t t0 = plat_ticks();
    n = can_tx_command(c, id, bus, d);
    if (with_diag) {
        link_ticks += plat_ticks() - t0;
    } else {
        resent_ticks += plat_ticks() - t0; /* the answer to a re-sent state */
    }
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
    *p++ = ' ';
    p = plat_fmt_dec(p, resent_ticks);
    *p++ = '\n';
    *p = '\0';
    plat_puts(line);
    resent_ticks = 0u;
    if (with_diag) { /* else the next cycle's frames already parsed stay with the next cycle */
        link_ticks = 0u;
    }
#ifdef PIL_DIAG
    if (with_diag) {
        write_diag(c->cycle);
    }
#else
    (void)with_diag;
#endif
    if (c->cycle % 1000 == 999) {
        plat_put_kv("STACK", plat_stack_used()); /* outside the counted work */
    }
}

/* the law on the newest complete state (lockstep: at its arrival; PIL_TICK: at the cycle tick) */
static void run_pending(void)
{
    app_cmd_t c;
    uint32_t t1, t2;
    int r;
    t1 = plat_ticks();
    r = app_run_pending(&APP, &c);
    t2 = plat_ticks();
    if (r == 1) { /* the law ran */
        on_cycle_answer(&c, t2 - t1, 1);
    } else if (r != 0) { /* a resend of the state answered: the same command again */
        on_cycle_answer(&c, t2 - t1, 0);
    }
}

/* one CAN frame of bus b, from slcan text or from the bxCAN; t0: when its handling began */
static void on_frame(int b, uint32_t id, const uint8_t d[8], int dlc, uint32_t t0)
{
    if (b == 0 && param_rx_owns(id)) {
        prx_reply_t r;
        if (param_rx_frame(&PRX, id, d, dlc, &r)) {
            param_reply(&r);
            plat_puts(r.code == PRX_ACCEPTED ? "PARAMS accepted\n" : (r.code == PRX_MAINT_GRANTED ? "MAINTENANCE\n" : ""));
        }
        return; /* the parameter path is no cycle's link cost */
    }
    if (PA.running && !PRX.maintenance) {
        app_state_t s;
        uint32_t *const acc = can_rx_repeat(&RX, b, id, d, dlc) ? &resent_ticks : &link_ticks;
        if (can_rx_frame(&RX, &APP.link, b, id, d, dlc, &s)) {
            s.utime = s.cycle * APP.dt_us;
            *acc += plat_ticks() - t0;
            param_app_note_rest(&PA, &s); /* the board's supervision, a compare per joint: neither the link's work nor the law's */
            app_offer(&APP, &s);
#ifndef PIL_TICK
            run_pending();
#endif
            keep_state_at_rest(); /* after the answer: a save stalls the next cycle, not this one */
            return;
        }
        *acc += plat_ticks() - t0;
        return;
    }
    link_ticks += plat_ticks() - t0;
}

#ifndef PIL_LINK_CAN
static void on_line(int b, const char *l, int n)
{
    uint32_t id = 0;
    uint8_t d[8];
    int dlc = 0, r;
    const uint32_t t0 = plat_ticks();
    r = slcan_parse_line(l, n, &id, &dlc, d);
    if (r == 0) {
        link_ticks += plat_ticks() - t0;
        link_putc(b, '\r'); /* S8, O, C, V, ...: acknowledged */
        return;
    }
    if (r < 0) {
        APP.link.rx_bad_decode++;
        link_ticks += plat_ticks() - t0;
        return;
    }
    on_frame(b, id, d, dlc, t0);
}

static void poll_links(void)
{
    int b;
    for (b = 0; b < 2; ++b) {
        uint8_t ch;
        while (link_getc(b, &ch)) {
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
#else
static void poll_links(void)
{
    int b, dlc;
    uint32_t id;
    uint8_t d[8];
    for (b = 0; b < 2; ++b) {
        uint32_t t0 = plat_ticks();
        while (link_recv_frame(b, &id, d, &dlc)) {
            on_frame(b, id, d, dlc, t0);
            t0 = plat_ticks();
        }
    }
}
#endif

int main(void)
{
    plat_init();
    plat_stack_paint();
    link_init();
#ifdef PIL_DIAG
    diag_fd = plat_diag_open("pil_diag.bin");
#endif
    plat_puts("COUNTER ");
    plat_puts(plat_counter_name());
    plat_puts("\n");
    plat_put_kv("INSNS_PER_TICK", plat_insns_per_tick());
#ifdef PIL_TICK
    if (plat_tick_init(1000u) != 0) {
        plat_puts("TICK cannot run at 1 kHz from this clock\n");
        plat_exit(5);
    }
    plat_puts("MODE tick\n");
#else
    plat_puts("MODE lockstep\n");
#endif
    {
        uint8_t key[PRX_KEY_MAX];
        uint32_t i, n = DEVICE_KEY.magic == DEVICE_KEY_MAGIC ? DEVICE_KEY.len : 0u;
        for (i = 0; i < PRX_KEY_MAX; ++i) {
            key[i] = DEVICE_KEY.key[i];
        }
        param_app_init(&PA, &APP, &APP_CHECK, &PARAMS, APP_SECONDS(0.001));
        param_rx_init(&PRX, key, n <= PRX_KEY_MAX ? n : 0u, 0u, param_app_safe, apply_set, &PA);
        param_rx_set_store(&PRX, keep_set);
        memset(key, 0, sizeof key);
        plat_puts(PRX.key_len != 0u ? "KEY provisioned\n" : "KEY none: no parameter set will be taken\n");
    }
    board_store_open(&STORE);
    boot_from_store();
    plat_puts("PIL ready\n");
    for (;;) {
        poll_links();
#ifdef PIL_TICK
        if (plat_tick_due()) {
            run_pending(); /* nothing pending: the plant's state did not come this period (the plant holds) */
        }
#endif
    }
}
