/* The STM32F405's flash driver (flash_f4.c) and the A/B record store (flash_store.c) against a
 * register-level fake of the flash controller (RM0090 section 3), with power cuts.
 *
 * The fake plays the controller from its registers (the SVD's layout) in every bounded wait (hw_poll):
 *   - KEYR: KEY1 then KEY2 clears LOCK; any other value locks FLASH_CR until reset;
 *   - CR: STRT with SER starts a sector erase, BSY for ERASE_POLLS polls, erasing the sector in pieces;
 *     a word written to a sector with PG set starts programming it, BSY for PROG_POLLS polls, and the
 *     cells only lose bits (cell &= value); a write without PG, or while locked, is a sequence error
 *     (PGSERR, nothing programmed); PSIZE other than x32 is a parallelism error (PGPERR);
 *   - SR: EOP after an operation; error bits cleared by writing 1;
 *   - a power cut at a given poll: the running erase leaves the sector partly erased, a running program
 *     leaves its word partly programmed (a random part of the bits it clears), and control returns to
 *     the test (longjmp) as at a reset; the registers come back at their reset values.
 * The sectors are sectors 10 and 11 (128 kB each): the bus view the driver reads and writes, and the cells. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "flash_store_f4.h"

#define SECT_WORDS (0x20000u / 4u)
#define ERASE_POLLS 256u /* 512 bytes of the sector a poll */
#define PROG_POLLS 2u
#define SCAN_WORDS 4096u /* 16 kB: the largest record the tests save is 8 kB */

static uint32_t bus[2][SECT_WORDS];  /* what the driver sees at the sectors' addresses */
static uint32_t cell[2][SECT_WORDS]; /* the flash cells */
static stm32_flash_t R;
static uint32_t sr_placed, cr_placed;
static int hard_locked, key_stage;
enum { IDLE, ERASING, PROGRAMMING };
static int op, op_sector;
static uint32_t op_left, op_index, op_value, prog_hint[2];
static long polls, cut_at = -1;
static jmp_buf power;
static uint32_t rng = 12345u;
static uint32_t erases, programs;

static uint32_t rnd(void)
{
    rng = rng * 1664525u + 1013904223u;
    return rng >> 8;
}

static void fake_reset_registers(void)
{
    memset(&R, 0, sizeof R);
    R.CR = FLASH_CR_LOCK_Msk; /* RM0090 3.9.5: reset value 0x80000000 */
    cr_placed = R.CR;
    sr_placed = R.SR;
    hard_locked = 0;
    key_stage = 0;
    op = IDLE;
}

static void power_up(void)
{
    fake_reset_registers();
    memcpy(bus, cell, sizeof bus); /* the bus reads the cells */
}

static void erase_all(void)
{
    memset(cell, 0xFF, sizeof cell);
    power_up();
}

/* a word written on the bus differs from its cell: where (sector and index), starting at the hint */
static int find_write(int *sec, uint32_t *idx)
{
    int s;
    for (s = 0; s < 2; ++s) {
        uint32_t i;
        for (i = prog_hint[s]; i < prog_hint[s] + 64u && i < SECT_WORDS; ++i) {
            if (bus[s][i] != cell[s][i]) {
                *sec = s;
                *idx = i;
                return 1;
            }
        }
    }
    for (s = 0; s < 2; ++s) { /* the records sit at the sectors' start: the first SCAN_WORDS are watched */
        uint32_t i;
        for (i = 0; i < SCAN_WORDS; ++i) {
            if (bus[s][i] != cell[s][i]) {
                *sec = s;
                *idx = i;
                return 1;
            }
        }
    }
    return 0;
}

static void finish_op(void)
{
    R.SR = (R.SR & ~FLASH_SR_BSY_Msk) | FLASH_SR_EOP_Msk;
    op = IDLE;
}

static void cut_now(void)
{
    if (op == ERASING) { /* the erase stops where it is: the pieces erased so far, the rest as it was */
        const uint32_t done = (ERASE_POLLS - op_left) * (SECT_WORDS / ERASE_POLLS);
        uint32_t i;
        for (i = 0; i < done; ++i) {
            cell[op_sector][i] = 0xFFFFFFFFu;
        }
        cell[op_sector][done] |= rnd(); /* the piece in progress: some bits erased */
    } else if (op == PROGRAMMING) {        /* some of the bits the program clears are cleared */
        cell[op_sector][op_index] &= op_value | rnd();
    }
    power_up();
    longjmp(power, 1);
}

void hw_poll(void)
{
    ++polls;
    if (cut_at >= 0 && polls >= cut_at) {
        cut_at = -1;
        cut_now();
    }
    if (R.SR != sr_placed) { /* the driver wrote SR: a 1 clears that error or EOP bit (BSY is read-only) */
        const uint32_t written = R.SR;
        R.SR = sr_placed & ~(written & (FLASH_SR_ERRORS | FLASH_SR_EOP_Msk));
    }
    if (R.KEYR != 0u) {
        if (hard_locked) {
            /* locked until reset */
        } else if (key_stage == 0 && R.KEYR == FLASH_KEY1) {
            key_stage = 1;
        } else if (key_stage == 1 && R.KEYR == FLASH_KEY2) {
            R.CR &= ~FLASH_CR_LOCK_Msk;
            key_stage = 0;
        } else {
            hard_locked = 1;
            R.CR |= FLASH_CR_LOCK_Msk;
        }
        R.KEYR = 0u;
    }
    if (hard_locked) {
        R.CR |= FLASH_CR_LOCK_Msk;
    }
    if (op == IDLE) {
        int s;
        uint32_t i;
        if ((R.CR & FLASH_CR_STRT_Msk) != 0u) {
            R.CR &= ~FLASH_CR_STRT_Msk;
            if ((R.CR & FLASH_CR_LOCK_Msk) != 0u || (R.CR & FLASH_CR_SER_Msk) == 0u) {
                R.SR |= FLASH_SR_PGSERR_Msk;
            } else {
                const uint32_t snb = (R.CR & FLASH_CR_SNB_Msk) >> FLASH_CR_SNB_Pos;
                if (snb == 10u || snb == 11u) {
                    op = ERASING;
                    op_sector = (int)snb - 10;
                    op_left = ERASE_POLLS;
                    R.SR |= FLASH_SR_BSY_Msk;
                    erases++;
                } else {
                    R.SR |= FLASH_SR_WRPERR_Msk; /* the test's part protects every other sector */
                }
            }
        } else if (find_write(&s, &i)) {
            const uint32_t v = bus[s][i];
            bus[s][i] = cell[s][i]; /* the bus reads the cells until the program ends */
            if ((R.CR & FLASH_CR_LOCK_Msk) != 0u || (R.CR & FLASH_CR_PG_Msk) == 0u) {
                R.SR |= FLASH_SR_PGSERR_Msk;
            } else if (((R.CR & FLASH_CR_PSIZE_Msk) >> FLASH_CR_PSIZE_Pos) != 2u) {
                R.SR |= FLASH_SR_PGPERR_Msk;
            } else {
                op = PROGRAMMING;
                op_sector = s;
                op_index = i;
                op_value = v;
                op_left = PROG_POLLS;
                prog_hint[s] = i;
                R.SR |= FLASH_SR_BSY_Msk;
                programs++;
            }
        }
    } else if (--op_left == 0u) {
        if (op == ERASING) {
            memset(cell[op_sector], 0xFF, sizeof cell[op_sector]);
            memcpy(bus[op_sector], cell[op_sector], sizeof bus[op_sector]);
            prog_hint[op_sector] = 0u;
        } else {
            cell[op_sector][op_index] &= op_value; /* programming only clears bits */
            bus[op_sector][op_index] = cell[op_sector][op_index];
        }
        finish_op();
    }
    sr_placed = R.SR;
    cr_placed = R.CR;
}

static flash_store_t S;

static void store_init(void)
{
    S.ops = &FLASH_F4_OPS;
    S.dev = &R;
    S.sector[0] = 10;
    S.sector[1] = 11;
    S.base[0] = bus[0];
    S.base[1] = bus[1];
    S.size = 0x20000u;
}

static void payload(uint8_t *p, uint32_t n, uint32_t tag)
{
    uint32_t i;
    for (i = 0; i < n; ++i) {
        p[i] = (uint8_t)(tag * 31u + i * 7u + (i >> 8));
    }
}

static void test_sector_map(void **st)
{
    (void)st;
    assert_int_equal(flash_sector_addr(0), 0x08000000u);
    assert_int_equal(flash_sector_addr(4), 0x08010000u);
    assert_int_equal(flash_sector_addr(5), 0x08020000u);
    assert_int_equal(flash_sector_addr(9), 0x080A0000u);
    assert_int_equal(flash_sector_addr(10), 0x080C0000u);
    assert_int_equal(flash_sector_addr(11), 0x080E0000u);
    assert_int_equal(flash_sector_size(3), 0x4000u);
    assert_int_equal(flash_sector_size(4), 0x10000u);
    assert_int_equal(flash_sector_size(11), 0x20000u);
    assert_int_equal(flash_sector_size(12), 0u);
}

static void test_unlock_erase_program_lock(void **st)
{
    uint32_t w[3] = {0x12345678u, 0xFFFF0000u, 0u};
    (void)st;
    erase_all();
    memset(cell[0], 0, sizeof cell[0]);
    power_up();
    assert_int_equal(flash_program(&R, bus[0], w, 1), FLASH_ERR_LOCKED); /* locked after reset */
    assert_int_equal(flash_unlock(&R), FLASH_OK);
    assert_int_equal(flash_erase_sector(&R, 10), FLASH_OK);
    assert_int_equal(cell[0][0], 0xFFFFFFFFu);
    assert_int_equal(cell[0][SECT_WORDS - 1], 0xFFFFFFFFu);
    assert_int_equal(flash_program(&R, bus[0] + 8, w, 3), FLASH_OK);
    assert_memory_equal(&cell[0][8], w, sizeof w);
    /* programming only clears bits: a second value over a programmed word does not read back */
    {
        const uint32_t again = 0x0000FFFFu;
        assert_int_equal(flash_program(&R, bus[0] + 9, &again, 1), FLASH_ERR_VERIFY);
        assert_int_equal(cell[0][9], 0u);
    }
    assert_int_equal(flash_erase_sector(&R, 3), FLASH_ERR_HW); /* a protected sector: WRPERR */
    assert_true((flash_last_sr() & FLASH_SR_WRPERR_Msk) != 0u);
    assert_int_equal(flash_erase_sector(&R, 10), FLASH_OK);        /* the error bits cleared by the next */
    assert_int_equal(flash_erase_sector(&R, 12), FLASH_ERR_ARG);
    flash_lock(&R);
    assert_int_equal(flash_erase_sector(&R, 10), FLASH_ERR_LOCKED);
    /* a wrong key locks the controller until reset */
    R.KEYR = 0x11111111u;
    hw_poll();
    assert_int_equal(flash_unlock(&R), FLASH_ERR_LOCKED);
    power_up();
    assert_int_equal(flash_unlock(&R), FLASH_OK);
}

static void test_the_store_saves_and_loads(void **st)
{
    static uint8_t a[6000], out[6000];
    uint32_t len = 0, seq = 0, i;
    (void)st;
    erase_all();
    store_init();
    assert_int_equal(flash_store_load(&S, out, sizeof out, &len, &seq), FS_NONE);
    for (i = 1; i <= 5; ++i) {
        payload(a, sizeof a - i, i);
        assert_int_equal(flash_store_save(&S, a, sizeof a - i), FS_OK);
        assert_int_equal(flash_store_load(&S, out, sizeof out, &len, &seq), FS_OK);
        assert_int_equal(seq, i);
        assert_int_equal(len, sizeof a - i);
        assert_memory_equal(out, a, len);
        assert_int_equal(flash_store_newest(&S, NULL), (int)((i + 1u) % 2u)); /* alternating: A, B, A, ... */
    }
    assert_int_equal(flash_store_load(&S, out, 100, &len, &seq), FS_ERR_SIZE);
    assert_memory_equal(bus, cell, sizeof bus); /* nothing was written but through the controller */
}

/* a save cut by the power at poll `at` (from the save's start), then a reset and a load. Returns the load's
 * seq (0: none) and checks its payload is the old newest record's or the new one's, whole. */
static uint32_t cut_save(uint32_t at, uint32_t new_tag, uint32_t len, uint32_t old_seq, uint32_t old_tag,
                         uint32_t old_len, int *corrupt, int *cut)
{
    static uint8_t a[8192], out[8192], want[8192];
    uint32_t got_len = 0, got_seq = 0;
    int r;
    payload(a, len, new_tag);
    store_init();
    polls = 0;
    cut_at = (long)at;
    *cut = 0;
    if (setjmp(power) == 0) {
        (void)flash_store_save(&S, a, len);
        cut_at = -1;
    } else {
        *cut = 1;
    }
    store_init();
    r = flash_store_load(&S, out, sizeof out, &got_len, &got_seq);
    if (r == FS_NONE) {
        *corrupt += old_seq != 0u; /* the old record was lost */
        return 0u;
    }
    if (got_seq == old_seq) {
        payload(want, old_len, old_tag);
        *corrupt += !(got_len == old_len && memcmp(out, want, old_len) == 0);
    } else if (got_seq == old_seq + 1u) {
        *corrupt += !(got_len == len && memcmp(out, a, len) == 0);
    } else {
        *corrupt += 1;
    }
    return got_seq;
}

/* the counts as JSON into the file $FLASH_CUTS_JSON names, when set (make robustness's board step) */
static void report_cuts(uint32_t every_poll, uint32_t random, uint32_t polls_6k, uint32_t kept_new, uint32_t kept_old,
                        int corrupt)
{
    const char *path = getenv("FLASH_CUTS_JSON");
    FILE *f;
    if (path == NULL || (f = fopen(path, "w")) == NULL) {
        return;
    }
    fprintf(f, "{\"cuts_at_every_poll_of_a_64_byte_save\": %u, \"random_cuts_of_6kB_saves\": %u, "
               "\"polls_per_6kB_save\": %u, \"loads_of_the_new_record\": %u, \"loads_of_the_old_record\": %u, "
               "\"cuts\": %u, \"corrupt_loads\": %d}\n",
            every_poll, random, polls_6k, kept_new, kept_old, every_poll + random, corrupt);
    fclose(f);
}

static void test_a_power_cut_at_every_step_loses_no_record(void **st)
{
    /* one save of a small record, cut at every poll of it in turn; then 1000 cuts at random polls of
     * saves of a 6 kB record (the parameter set and the learnt state), each save starting from what the
     * cut before it left */
    uint32_t total, at, seq = 0, tag = 1, len = 64, cuts = 0, kept_new = 0, kept_old = 0, every_poll_cuts;
    int corrupt = 0, cut = 0;
    (void)st;
    erase_all();
    store_init();
    {
        static uint8_t a[64];
        payload(a, 64, 1);
        assert_int_equal(flash_store_save(&S, a, 64), FS_OK); /* seq 1 in sector A */
    }
    memcpy(cell, bus, sizeof cell);
    {
        static uint32_t saved[2][SECT_WORDS];
        memcpy(saved, cell, sizeof saved);
        /* how many polls a whole save takes */
        polls = 0;
        {
            static uint8_t b[64];
            payload(b, 64, 2);
            store_init();
            assert_int_equal(flash_store_save(&S, b, 64), FS_OK);
        }
        total = (uint32_t)polls;
        assert_true(total > ERASE_POLLS);
        for (at = 1; at <= total; ++at) {
            uint32_t got;
            memcpy(cell, saved, sizeof cell);
            power_up();
            got = cut_save(at, 2, 64, 1, 1, 64, &corrupt, &cut);
            cuts += (uint32_t)cut;
            assert_true(got == 1u || got == 2u);
            assert_true(cut || got == 2u);
        }
        print_message("flash store: %u polls a 64-byte save, cut at each: %u cuts, %d corrupt loads\n", total, cuts,
                      corrupt);
    }
    every_poll_cuts = cuts;
    /* 1000 random cuts in a chain of 6 kB saves, at polls up to 5 % past a whole save's */
    erase_all();
    len = 6000;
    {
        static uint8_t b[6000];
        store_init();
        payload(b, len, 0);
        polls = 0;
        assert_int_equal(flash_store_save(&S, b, len), FS_OK);
        total = (uint32_t)polls;
    }
    erase_all();
    seq = 0;
    {
        uint32_t n, whole = 0;
        uint32_t old_tag = 0, old_len = 0;
        for (n = 0; n < 1000u; ++n) {
            uint32_t got, at_r;
            tag++;
            at_r = 1u + rnd() % (total + total / 20u);
            got = cut_save(at_r, tag, len, seq, old_tag, old_len, &corrupt, &cut);
            cuts += (uint32_t)cut;
            if (!cut) {
                whole++;
            }
            if (got == seq + 1u) {
                kept_new++;
                old_tag = tag;
                old_len = len;
            } else {
                kept_old++;
            }
            seq = got;
        }
        print_message("flash store: 1000 random cuts of 6 kB saves (%u polls a save; %u finished first): new record "
                      "%u, old %u, %d corrupt loads\n", total, whole, kept_new, kept_old, corrupt);
        report_cuts(every_poll_cuts, cuts - every_poll_cuts, total, kept_new, kept_old, corrupt);
        assert_true(kept_new > 0u && kept_old > 0u);
    }
    assert_int_equal(corrupt, 0);
    assert_true(cuts >= 1000u);
}

static void test_a_store_with_a_bad_crc_or_commit_is_not_loaded(void **st)
{
    static uint8_t a[100], out[100];
    uint32_t len, seq;
    (void)st;
    erase_all();
    store_init();
    payload(a, 100, 5);
    assert_int_equal(flash_store_save(&S, a, 100), FS_OK);
    assert_int_equal(flash_store_save(&S, a, 100), FS_OK); /* seq 2 in B, seq 1 in A */
    cell[1][10] &= 0xFFFFFFFEu;                             /* a bit of B's payload lost */
    power_up();
    assert_int_equal(flash_store_load(&S, out, sizeof out, &len, &seq), FS_OK);
    assert_int_equal(seq, 1); /* A's */
    cell[0][FS_HEAD / 4u + 25u] = 0xFFFFFFFFu; /* A's commit word erased */
    power_up();
    assert_int_equal(flash_store_load(&S, out, sizeof out, &len, &seq), FS_NONE);
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_sector_map),
        cmocka_unit_test(test_unlock_erase_program_lock),
        cmocka_unit_test(test_the_store_saves_and_loads),
        cmocka_unit_test(test_a_power_cut_at_every_step_loses_no_record),
        cmocka_unit_test(test_a_store_with_a_bad_crc_or_commit_is_not_loaded),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
