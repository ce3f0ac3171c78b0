#include "link_host.h"

#include <string.h>

static bool host_joined(void *self) { return ((link_host_t *)self)->joined; }

static link_status_t host_send(void *self, uint8_t fport, const uint8_t *data, size_t len)
{
    link_host_t *lh = self;
    link_host_frame_t *f;

    if (data == NULL && len != 0) {
        return LINK_ERR_ARGUMENT;
    }
    if (!lh->joined) {
        return LINK_ERR_NOT_JOINED;
    }
    if (len > LINK_MAX_PAYLOAD) {
        return LINK_ERR_TOO_LONG;
    }
    if (lh->count == LINK_HOST_QUEUE) {
        /* Nobody read the old ones: lose the oldest, as a real network
         * server forgets unread events, and keep the newest. */
        lh->head = (lh->head + 1u) % LINK_HOST_QUEUE;
        lh->count--;
        lh->dropped++;
    }
    f = &lh->queue[(lh->head + lh->count) % LINK_HOST_QUEUE];
    f->fport = fport;
    f->len = (uint8_t)len;
    if (len != 0) {
        memcpy(f->data, data, len);
    }
    lh->count++;
    lh->sent++;
    return LINK_OK;
}

static void host_process(void *self) { (void)self; }

static const link_ops_t host_ops = {host_joined, host_send, host_process};

void link_host_init(link_host_t *lh, link_rx_fn on_rx, void *rx_ctx, bool joined)
{
    memset(lh, 0, sizeof(*lh));
    lh->on_rx = on_rx;
    lh->rx_ctx = rx_ctx;
    lh->joined = joined;
}

link_t link_host_as_link(link_host_t *lh)
{
    link_t l = {&host_ops, lh};
    return l;
}

void link_host_set_joined(link_host_t *lh, bool joined) { lh->joined = joined; }

void link_host_deliver(link_host_t *lh, uint8_t fport, const uint8_t *data, size_t len)
{
    if (lh->on_rx != NULL) {
        lh->on_rx(lh->rx_ctx, fport, data, len);
    }
}

bool link_host_pop(link_host_t *lh, link_host_frame_t *out)
{
    if (lh->count == 0) {
        return false;
    }
    if (out != NULL) {
        *out = lh->queue[lh->head];
    }
    lh->head = (lh->head + 1u) % LINK_HOST_QUEUE;
    lh->count--;
    return true;
}
