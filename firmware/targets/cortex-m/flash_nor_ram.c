/* A NOR flash made of RAM, at the STM32F405's datasheet times (flash_nor_ram.h). */
#include "flash_nor_ram.h"

#include "board_store.h"

#include "platform.h"

/* until t0 + ns of virtual time; the time waited added to *acc */
static void wait_until(int64_t t0, int64_t ns, int64_t *acc)
{
    const int64_t w0 = plat_ns();
    while (plat_ns() - t0 < ns) {
    }
    *acc += plat_ns() - w0;
}

static int fnr_unlock(void *dev)
{
    ((fnr_dev_t *)dev)->unlocked = 1;
    return 0;
}

static void fnr_lock(void *dev)
{
    ((fnr_dev_t *)dev)->unlocked = 0;
}

static int fnr_erase(void *dev, int sector)
{
    fnr_dev_t *d = (fnr_dev_t *)dev;
    volatile uint32_t *w;
    const uint32_t words = FNR_SECTOR / 4u;
    uint32_t i;
    int64_t t0;
    if (!d->unlocked) {
        return -1;
    }
    if (sector < 0 || sector > 1) {
        return -4;
    }
    w = (volatile uint32_t *)(uintptr_t)(FNR_BASE + (uint32_t)sector * FNR_SECTOR);
    t0 = plat_ns();
    for (i = 0; i < words; ++i) { /* the sector erases from its start over the erase time */
        w[i] = 0xFFFFFFFFu;
        wait_until(t0, (FNR_ERASE_NS * (int64_t)(i + 1u)) / (int64_t)words, &d->wait_ns);
    }
    d->erases++;
    return 0;
}

static int fnr_program(void *dev, volatile uint32_t *dst, const uint32_t *src, uint32_t n)
{
    fnr_dev_t *d = (fnr_dev_t *)dev;
    uint32_t i;
    const uintptr_t a = (uintptr_t)dst;
    if (!d->unlocked) {
        return -1;
    }
    if ((a & 3u) != 0u || a < FNR_BASE || a + 4u * n > FNR_BASE + 2u * FNR_SECTOR) {
        return -4;
    }
    for (i = 0; i < n; ++i) {
        const int64_t t0 = plat_ns();
        dst[i] &= src[i]; /* NOR: programming only clears bits */
        wait_until(t0, FNR_PROG_NS, &d->wait_ns);
        d->programs++;
        if (dst[i] != src[i]) {
            return -5; /* a bit that had to be set: the word was not erased */
        }
    }
    return 0;
}

const fs_flash_ops_t FNR_OPS = {fnr_unlock, fnr_lock, fnr_erase, fnr_program};

void flash_store_nor_ram(flash_store_t *s, fnr_dev_t *dev)
{
    dev->unlocked = 0;
    dev->erases = 0u;
    dev->programs = 0u;
    dev->wait_ns = 0;
    s->ops = &FNR_OPS;
    s->dev = dev;
    s->sector[0] = 0;
    s->sector[1] = 1;
    s->base[0] = (const volatile uint32_t *)(uintptr_t)FNR_BASE;
    s->base[1] = (const volatile uint32_t *)(uintptr_t)(FNR_BASE + FNR_SECTOR);
    s->size = FNR_SECTOR;
}

static fnr_dev_t BOARD_DEV;

void board_store_open(flash_store_t *s)
{
    flash_store_nor_ram(s, &BOARD_DEV);
}

int64_t board_store_wait_ns(void)
{
    const int64_t w = BOARD_DEV.wait_ns;
    BOARD_DEV.wait_ns = 0;
    return w;
}
