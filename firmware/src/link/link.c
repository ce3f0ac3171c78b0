#include "link.h"

const char *link_status_name(link_status_t status)
{
    switch (status) {
    case LINK_OK: return "ok";
    case LINK_ERR_NOT_JOINED: return "not joined";
    case LINK_ERR_BUSY: return "busy";
    case LINK_ERR_TOO_LONG: return "too long";
    case LINK_ERR_ARGUMENT: return "argument";
    }
    return "?";
}
