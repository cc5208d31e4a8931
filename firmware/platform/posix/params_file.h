/**
 * @file params_file.h
 * @brief The controller configuration file the host writes: a 24-byte
 *        header ("VDCP", version 1, payload size, scalar size, CRC-32 of the
 *        payload, reserved) followed by the raw vdc_ctrl_params_t. A file of
 *        another build (size or scalar), a truncated or corrupted one is
 *        refused with a message that says which.
 */
#ifndef VDC_PARAMS_FILE_H
#define VDC_PARAMS_FILE_H
#include <stddef.h>
#include <stdint.h>

uint32_t params_crc32(const void *data, size_t n);
/** Validate a parameter file's bytes and copy the payload to dst. 0, or -1 with a message in err. */
int params_parse(const uint8_t *buf, size_t n, void *dst, size_t size, uint32_t real_size, char *err, size_t errlen);
/** Read and parse a file (messages on stderr). */
int params_file_read(const char *path, void *dst, size_t size, uint32_t real_size);

#endif
