/** @file crt0.h  @brief The start-up every target shares (crt0.c). */
#ifndef CRT0_H
#define CRT0_H
/** .data copy, .bss zero, FPU on (CPACR, DSB, ISB). */
void crt_init(void);
/** The console line, then plat_exit(code): the fault handlers of each startup.c. */
void crt_fault(const char *what, int code);
#endif
