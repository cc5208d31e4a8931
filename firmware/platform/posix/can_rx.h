/**
 * @file can_rx.h
 * @brief The controller's CAN frame handling without I/O (used by link_can.c,
 *        the fuzzer and a board port): slcan line parsing, assembling the
 *        plant's frame set of one cycle (CRC, alive counter, SYNC cycle
 *        counter, SNA -> NaN), and encoding the command frames.
 */
#ifndef VDC_CAN_RX_H
#define VDC_CAN_RX_H
#include <stdint.h>

#include "app.h"

/** A decoded signal. In the float and double builds a float from cantools' decoders, an SNA as NaN. In the
 *  fixed-point build the law's Q31.32 scalar, decoded from the raw integer with integer operations only: the
 *  DBC's scales are powers of two (q, qd: a shift, exact) or 1/n (forces, torques: raw / n, rounded to
 *  nearest, vdc_qreal.h), and an SNA is CAN_SNA_Q (INT64_MAX, the fixed-point build's stand-in for NaN, which
 *  every input range of the law refuses). */
#ifdef VDC_REAL_Q
typedef vdc_real can_val_t;
#define CAN_SNA_Q INT64_MAX
#else
typedef float can_val_t;
#endif

typedef struct {
    uint32_t have;          /* bit 0 SYNC, 1 JQ, 2 JQD, 3 WRIST, 4 TAU (in the set only when AppliedAge is not 0) */
    int alive;
    uint32_t cycle;
    int applied_age;        /* SYNC's AppliedAge (0..15) */
    can_val_t contact;
    can_val_t q[3], qd[3], w[3];
    can_val_t tau[3];       /* TAU: the torques the plant holds [N m] */
} can_bus_set_t;

typedef struct {
    can_bus_set_t set[2];
    uint32_t done;          /* 1: a set has completed since the reset */
    int done_alive;         /* the alive counter of the set completed last */
} can_rx_t;

void can_rx_reset(can_rx_t *r);
/**
 * One received frame of bus 0 (a) or 1 (b). Returns 1 when it completes the
 * cycle's set (then *s holds the state), 0 otherwise. Broken frames and
 * frames of another cycle count in link->rx_bad_frame.
 */
int can_rx_frame(can_rx_t *r, app_link_t *link, int bus, uint32_t id, const uint8_t *d, int dlc, app_state_t *s);
/**
 * 1 when a state frame repeats one already taken: a frame of the set completed last (same alive counter),
 * a second copy of a slot of its bus's incomplete set (same alive counter), or a TAU frame that comes after
 * other frames of its set (a plant sends TAU first, so it opens a re-sent copy); 0 otherwise (the CRC is not
 * checked). A retrying host's copies tell themselves apart from the next cycle's frames this way (lockstep:
 * the next cycle's alive counter is the next value). Lets a link count its work on them apart.
 */
int can_rx_repeat(const can_rx_t *r, int bus, uint32_t id, const uint8_t *d, int dlc);
/** The frames that answer a command: CMD_A, CMD_B and, when due, STATUS_A. Returns how many (2 or 3). */
int can_tx_command(const app_cmd_t *c, uint32_t id[3], int bus[3], uint8_t data[3][8]);
/** A standard data frame of 8 bytes as an slcan line with its CR ("tIII8DD...DD\r", 22 characters) into buf. Returns 22. */
int slcan_format_frame(char buf[32], uint32_t id, const uint8_t d[8]);
/** One slcan line without its CR: 1 a standard frame (id, dlc, data filled), 0 a command, -1 malformed. */
int slcan_parse_line(const char *l, int n, uint32_t *id, int *dlc, uint8_t d[8]);

/* shared with can_fd.c (the CAN FD frames keep the classic frames' conventions) */
/** SNA (the most negative raw value of a signed 16- or 17-bit physical signal) as NaN, else value. */
float can_sna16(int16_t raw, float value);
float can_sna17(int32_t raw, float value);
/** v moved half a quantum away from zero: the generated encoders truncate, so this rounds to nearest. */
float can_round(float v, float scale);
/** A torque ready for the generated encoders (which truncate): NaN as 0, saturated inside +-327.67 N m (never onto
 *  the SNA value), moved half a quantum away from zero (rounding to the nearest 0.01 N m). */
float can_tau_ready(vdc_real tau);
#ifdef VDC_REAL_Q
/** The fixed-point build's torque signal: the raw value (0.01 N m a count) of tau rounded to nearest (ties away
 *  from zero), saturated at +-32767 (never the SNA value), CAN_SNA_Q as 0: the float build's can_tau_ready and
 *  encoder, in integer operations. */
int16_t can_tau_raw_q(vdc_real tau);
#endif
/** The command frames' mode: 0 ok, 1 timeout (safe state), 2 input refused, 3 another fault. */
int can_cmd_mode(int32_t status);
/** STATUS frame fields from a command: cycle and flags truncated to 16 bits, status and bad_index saturated. */
void can_status_fields(const app_cmd_t *c, uint16_t *cycle, int8_t *status, uint16_t *flags, int16_t *bad_index);
/** A hex digit's value, -1 if c is none. */
int slcan_hexval(char c);
#endif
