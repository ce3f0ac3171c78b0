/* Link for an image built without a LoRaWAN stack: never joined, so the node
 * runs its default light and the console only (bench use without a gateway). */
#include "link.h"

static bool none_joined(void *self)
{
    (void)self;
    return false;
}

static link_status_t none_send(void *self, uint8_t fport, const uint8_t *data, size_t len)
{
    (void)self;
    (void)fport;
    (void)data;
    (void)len;
    return LINK_ERR_NOT_JOINED;
}

static void none_process(void *self) { (void)self; }

static const link_ops_t none_ops = {none_joined, none_send, none_process};

link_t link_image_init(link_rx_fn on_rx, void *rx_ctx)
{
    link_t l = {&none_ops, 0};
    (void)on_rx;
    (void)rx_ctx;
    return l;
}
