/**
 * @file board.h
 * @brief The pins and peripherals of the port (an ODrive v3-class board; change
 *        here for another board). Alternate functions from the STM32F405
 *        datasheet (DS8626, table 9).
 *
 *   USART1 PA9 TX / PA10 RX, AF7   the PIL link of bus a (slcan)
 *   USART2 PA2 TX / PA3 RX,  AF7   the PIL link of bus b (slcan)
 *   USART3 PB10 TX / PB11 RX, AF7  the console of the board builds (CONSOLE=usart3)
 *   CAN1   PB8 RX / PB9 TX,  AF9   bus a (LINK=can)
 *   CAN2   PB12 RX / PB13 TX, AF9  bus b (LINK=can)
 *   TIM2   the 1 kHz cycle tick of real-time mode (PIL_TICK)
 *   TIM5   the free-running count QEMU gives in place of DWT->CYCCNT
 */
#ifndef STM32_BOARD_H
#define STM32_BOARD_H
#include <stdint.h>

#include "hw.h"

#ifndef HSE_HZ
#define HSE_HZ 8000000u /* the ODrive v3's crystal */
#endif
#ifndef LINK_BAUD
/* the most USART2 makes from PCLK1 (42 MHz / 16). A cycle is at most 88 bytes of slcan text a bus and
 * direction (4 frames of 22 characters; 10 bits each on the line): 2.625 Mbit/s carries about 2,980
 * cycles/s, so 1 kHz takes a third of the line */
#define LINK_BAUD 2625000u
#endif
#ifndef CONSOLE_BAUD
#define CONSOLE_BAUD 115200u
#endif
#ifndef CAN_BITRATE
#define CAN_BITRATE 1000000u
#endif

#include "clock.h"
/** The clocks plat_init set up. */
const clock_info_t *board_clock(void);

/** Pin p of port g to alternate function af (push-pull, very high speed, pull-up on inputs). */
void gpio_af(stm32_gpio_t *g, uint32_t p, uint32_t af);
#endif
