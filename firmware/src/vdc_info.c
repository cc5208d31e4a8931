#include "vdc/vdc.h"

int vdc_real_size(void)
{
    return (int)sizeof(vdc_real);
}

const char *vdc_preset_name(void)
{
    return VDC_PRESET_NAME;
}

const char *vdc_version(void)
{
    return VDC_VERSION_STRING;
}
