/*
 * The LoRaWAN link as the app sees it: joined or not, send an uplink on a
 * port, and a callback for downlinks. Implementations: link_host (tests and
 * the virtual testbed), link_none (bench image without a radio stack) and
 * loramac/link_loramac (LoRaMac-node: OTAA join, then class C).
 */
#ifndef LINK_H
#define LINK_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* EU868 DR0 carries at most 51 bytes of application payload. */
#define LINK_MAX_PAYLOAD 51u

typedef enum {
    LINK_OK = 0,
    LINK_ERR_NOT_JOINED,
    LINK_ERR_BUSY,     /* queue full or stack busy: try again later */
    LINK_ERR_TOO_LONG,
    LINK_ERR_ARGUMENT
} link_status_t;

/* Called with each downlink, from the context that runs link_process(). */
typedef void (*link_rx_fn)(void *ctx, uint8_t fport, const uint8_t *data, size_t len);

typedef struct {
    bool (*joined)(void *self);
    link_status_t (*send)(void *self, uint8_t fport, const uint8_t *data, size_t len);
    void (*process)(void *self);
} link_ops_t;

typedef struct {
    const link_ops_t *ops;
    void *self;
} link_t;

static inline bool link_joined(const link_t *l) { return l->ops->joined(l->self); }

static inline link_status_t link_send(const link_t *l, uint8_t fport, const uint8_t *data, size_t len)
{
    return l->ops->send(l->self, fport, data, len);
}

static inline void link_process(const link_t *l) { l->ops->process(l->self); }

const char *link_status_name(link_status_t status);

/* The link of the target image, chosen at build time: link_none.c without a
 * LoRaWAN stack, loramac/link_loramac.c with LoRaMac-node. Starts joining. */
link_t link_image_init(link_rx_fn on_rx, void *rx_ctx);

#endif
