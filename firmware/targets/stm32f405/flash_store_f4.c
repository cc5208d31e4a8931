/* The A/B record store on the STM32F405's sectors 10 and 11 (flash_store_f4.h). */
#include "flash_store_f4.h"

#include "board_store.h"

static int f4_unlock(void *dev)
{
    return flash_unlock((stm32_flash_t *)dev);
}

static void f4_lock(void *dev)
{
    flash_lock((stm32_flash_t *)dev);
}

static int f4_erase(void *dev, int sector)
{
    return flash_erase_sector((stm32_flash_t *)dev, sector);
}

static int f4_program(void *dev, volatile uint32_t *dst, const uint32_t *src, uint32_t n)
{
    return flash_program((stm32_flash_t *)dev, dst, src, n);
}

const fs_flash_ops_t FLASH_F4_OPS = {f4_unlock, f4_lock, f4_erase, f4_program};

void flash_store_f4(flash_store_t *s, stm32_flash_t *f)
{
    s->ops = &FLASH_F4_OPS;
    s->dev = f;
    s->sector[0] = 10;
    s->sector[1] = 11;
    s->base[0] = (const volatile uint32_t *)(uintptr_t)flash_sector_addr(10);
    s->base[1] = (const volatile uint32_t *)(uintptr_t)flash_sector_addr(11);
    s->size = flash_sector_size(10);
}

void board_store_open(flash_store_t *s)
{
    flash_store_f4(s, FLASH);
}

int64_t board_store_wait_ns(void)
{
    return 0; /* the part's waits are BSY polls inside the driver, not counted apart */
}
