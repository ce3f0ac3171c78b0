/* Host link: uplinks go to a small queue the test reads back (when full, the
 * oldest is dropped and counted); downlinks are delivered on demand,
 * synchronously, like LmHandlerProcess() would. */
#ifndef LINK_HOST_H
#define LINK_HOST_H

#include "link.h"

#define LINK_HOST_QUEUE 16u

typedef struct {
    uint8_t fport;
    uint8_t len;
    uint8_t data[LINK_MAX_PAYLOAD];
} link_host_frame_t;

typedef struct {
    bool joined;
    link_rx_fn on_rx;
    void *rx_ctx;
    link_host_frame_t queue[LINK_HOST_QUEUE];
    size_t head;
    size_t count;
    uint32_t sent;    /* uplinks accepted in all */
    uint32_t dropped; /* oldest uplinks overwritten because nobody read them */
} link_host_t;

void link_host_init(link_host_t *lh, link_rx_fn on_rx, void *rx_ctx, bool joined);
link_t link_host_as_link(link_host_t *lh);
void link_host_set_joined(link_host_t *lh, bool joined);
/* Hands a downlink to the registered callback. */
void link_host_deliver(link_host_t *lh, uint8_t fport, const uint8_t *data, size_t len);
/* Oldest queued uplink; false when none. */
bool link_host_pop(link_host_t *lh, link_host_frame_t *out);

#endif
