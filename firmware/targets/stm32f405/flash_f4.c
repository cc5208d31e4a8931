/* The STM32F405's flash controller (flash_f4.h), RM0090 3.5 to 3.6 and 3.9. */
#include "flash_f4.h"

static uint32_t last_sr;

uint32_t flash_last_sr(void)
{
    return last_sr;
}

uint32_t flash_sector_addr(int sector)
{
    if (sector < 0 || sector > 11) {
        return 0u;
    }
    if (sector < 4) {
        return 0x08000000u + (uint32_t)sector * 0x4000u;
    }
    if (sector == 4) {
        return 0x08010000u;
    }
    return 0x08020000u + (uint32_t)(sector - 5) * 0x20000u;
}

uint32_t flash_sector_size(int sector)
{
    if (sector < 0 || sector > 11) {
        return 0u;
    }
    return sector < 4 ? 0x4000u : (sector == 4 ? 0x10000u : 0x20000u);
}

/* BSY clear within the bound, then the error bits: FLASH_OK, FLASH_ERR_TIMEOUT or FLASH_ERR_HW */
static int wait_done(stm32_flash_t *f)
{
    uint32_t n;
    for (n = 0; n < FLASH_WAIT_POLLS; ++n) {
        hw_poll(); /* first: a fake sets BSY in it, where the part sets it at the write that starts the operation */
        if ((f->SR & FLASH_SR_BSY_Msk) == 0u) {
            const uint32_t sr = f->SR;
            if ((sr & FLASH_SR_ERRORS) != 0u) {
                last_sr = sr;
                return FLASH_ERR_HW;
            }
            return FLASH_OK;
        }
    }
    last_sr = f->SR;
    return FLASH_ERR_TIMEOUT;
}

int flash_unlock(stm32_flash_t *f)
{
    if ((f->CR & FLASH_CR_LOCK_Msk) != 0u) {
        f->KEYR = FLASH_KEY1; /* RM0090 3.5.1: the two keys in this order; any other write locks until reset */
        hw_poll();
        f->KEYR = FLASH_KEY2;
        hw_poll();
    }
    return (f->CR & FLASH_CR_LOCK_Msk) != 0u ? FLASH_ERR_LOCKED : FLASH_OK;
}

void flash_lock(stm32_flash_t *f)
{
    f->CR |= FLASH_CR_LOCK_Msk;
    hw_poll();
}

/* a new operation starts with no error bits: they are cleared by writing 1 (RM0090 3.9.4) */
static int begin(stm32_flash_t *f)
{
    const int st = wait_done(f);
    if (st == FLASH_ERR_TIMEOUT) {
        return st;
    }
    f->SR = FLASH_SR_ERRORS | FLASH_SR_EOP_Msk;
    hw_poll();
    return (f->CR & FLASH_CR_LOCK_Msk) != 0u ? FLASH_ERR_LOCKED : FLASH_OK;
}

int flash_erase_sector(stm32_flash_t *f, int sector)
{
    int st;
    if (sector < 0 || sector > 11) {
        return FLASH_ERR_ARG;
    }
    if ((st = begin(f)) != FLASH_OK) {
        return st;
    }
    /* RM0090 3.6.3: SER and SNB, then STRT; PSIZE x32 sets the erase parallelism too */
    f->CR = (f->CR & ~(FLASH_CR_PG_Msk | FLASH_CR_MER_Msk | FLASH_CR_SNB_Msk | FLASH_CR_PSIZE_Msk)) | FLASH_CR_SER_Msk |
            ((uint32_t)sector << FLASH_CR_SNB_Pos) | (2u << FLASH_CR_PSIZE_Pos);
    f->CR |= FLASH_CR_STRT_Msk;
    st = wait_done(f);
    f->CR &= ~(FLASH_CR_SER_Msk | FLASH_CR_SNB_Msk);
    return st;
}

int flash_program(stm32_flash_t *f, volatile uint32_t *dst, const uint32_t *src, uint32_t n)
{
    uint32_t i;
    int st;
    if (((uintptr_t)dst & 3u) != 0u) {
        return FLASH_ERR_ARG;
    }
    if ((st = begin(f)) != FLASH_OK) {
        return st;
    }
    /* RM0090 3.6.4: PG with PSIZE x32, then each word written at its address, BSY awaited */
    f->CR = (f->CR & ~(FLASH_CR_SER_Msk | FLASH_CR_MER_Msk | FLASH_CR_PSIZE_Msk)) | FLASH_CR_PG_Msk |
            (2u << FLASH_CR_PSIZE_Pos);
    for (i = 0; i < n; ++i) {
        dst[i] = src[i];
        if ((st = wait_done(f)) != FLASH_OK) {
            break;
        }
        if (dst[i] != src[i]) {
            st = FLASH_ERR_VERIFY;
            break;
        }
    }
    f->CR &= ~FLASH_CR_PG_Msk;
    return st;
}
