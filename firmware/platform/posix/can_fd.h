/**
 * @file can_fd.h
 * @brief The controller's CAN FD frame handling without I/O (used by link_can.c with
 *        --transport canfd): the frames of firmware/can/dualarm_vdc_fd.dbc, packed and unpacked by the code
 *        cantools generates from it (build/can). One bus carries both arms of up to 7 joints:
 *        per cycle the plant sends STATE_FD_A and STATE_FD_B (64 bytes each: cycle, contact force, q, qd and
 *        the 6-D wrench of one arm), the controller answers CMD_FD_A and CMD_FD_B (16 bytes: 7 torques, mode)
 *        and STATUS_FD every 10th cycle and whenever the status is not 0. Every frame ends in an alive
 *        counter and a CRC-8 over its identifier and all bytes but the last (can_crc8_len).
 *        The slcan lines are the FD extension of the Lawicel protocol that python-can's slcan interface
 *        speaks: 'd' (FD) and 'b' (FD with bit-rate switch), three hex digits of identifier, one DLC code
 *        (0-8, 9 = 12 ... F = 64 bytes), the data in hex.
 */
#ifndef VDC_CAN_FD_H
#define VDC_CAN_FD_H
#include <stdint.h>

#include "app.h"

#define CAN_FD_MAX_LEN 64
#define CAN_FD_JOINTS 7

typedef struct {
    uint32_t have;               /* bit 0 STATE_FD_A, bit 1 STATE_FD_B */
    int alive;
    uint32_t cycle[2];           /* each arm's frame names its cycle */
    float contact;
    float q[2][CAN_FD_JOINTS], qd[2][CAN_FD_JOINTS], w[2][6];
    uint32_t done;               /* 1: a set has completed since the reset */
    int done_alive;              /* the alive counter of the set completed last */
} can_fd_rx_t;

void can_fd_rx_reset(can_fd_rx_t *r);
/**
 * One received frame. Returns 1 when it completes the cycle's set (then *s holds the state: 7 joints per arm,
 * the 6-D wrenches, the contact force; a signal's SNA value as NaN), 0 otherwise. A state frame of the wrong
 * length or with a bad CRC, and a frame of another cycle than the incomplete set's, count in link->rx_bad_frame
 * (the incomplete set is dropped). Frames of other identifiers are not the controller's: ignored.
 */
int can_fd_rx_frame(can_fd_rx_t *r, app_link_t *link, uint32_t id, const uint8_t *d, int len, app_state_t *s);
/** 1 when a state frame repeats one of the set completed last or of the incomplete set (same alive counter). */
int can_fd_rx_repeat(const can_fd_rx_t *r, uint32_t id, const uint8_t *d, int len);
/** The frames that answer a command: CMD_FD_A, CMD_FD_B and, when due, STATUS_FD. Returns how many (2 or 3). */
int can_fd_tx_command(const app_cmd_t *c, uint32_t id[3], int len[3], uint8_t data[3][CAN_FD_MAX_LEN]);
/** A frame as an slcan FD line with bit-rate switch and its CR ("bIIIL" + data + "\r") into buf (>= 134 bytes);
 *  len one of 0-8, 12, 16, 20, 24, 32, 48, 64. Returns the line's length, -1 for another len. */
int slcan_format_fd_frame(char *buf, uint32_t id, const uint8_t *d, int len);
/** One slcan line without its CR: 1 a standard frame, classic ('t') or FD ('d', 'b'), with id, len and data
 *  filled; 0 a command; -1 malformed. */
int slcan_parse_fd_line(const char *l, int n, uint32_t *id, int *len, uint8_t d[CAN_FD_MAX_LEN]);
/** The length of an FD DLC code (0-15), -1 for another code; and the code of a length (-1: not an FD length). */
int can_fd_dlc_len(int code);
int can_fd_len_dlc(int len);
#endif
