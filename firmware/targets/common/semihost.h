/**
 * @file semihost.h
 * @brief ARM semihosting (BKPT 0xAB): the console, a host file and the exit
 *        of the images that run in QEMU (-semihosting-config enable=on).
 *        On silicon without a debugger a semihosting call faults: the board
 *        builds of the STM32F405 port leave this module out (CONSOLE=usart3).
 */
#ifndef SEMIHOST_H
#define SEMIHOST_H
#include <stddef.h>
#include <stdint.h>

void semihost_puts(const char *s);
/** Open a host file for writing (binary, truncated); the handle, or -1. */
int semihost_open_wb(const char *path);
/** Write n bytes; 0 when all were written. */
int semihost_write(int handle, const void *buf, size_t n);
void semihost_exit(int code);
#endif
