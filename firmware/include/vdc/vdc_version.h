/**
 * @file vdc_version.h
 * @brief The version of dualarm-vdc: the one place it is written.
 *
 * The controller library reports it (vdc_version()), CMake's package reads it (dualarm_vdcConfigVersion.cmake,
 * the pkg-config file) and so does the Python package's metadata (pyproject.toml: scikit-build-core's regex
 * provider). Semantic versioning: MAJOR.MINOR.PATCH.
 */
#ifndef VDC_VERSION_H
#define VDC_VERSION_H

#define VDC_VERSION_MAJOR 0
#define VDC_VERSION_MINOR 9
#define VDC_VERSION_PATCH 0
#define VDC_VERSION_STRING "0.9.0"
/** One integer that orders versions: MAJOR * 10000 + MINOR * 100 + PATCH. */
#define VDC_VERSION_NUMBER (VDC_VERSION_MAJOR * 10000 + VDC_VERSION_MINOR * 100 + VDC_VERSION_PATCH)

#endif
