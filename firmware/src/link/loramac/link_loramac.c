/*
 * The link on LoRaMac-node's LmHandler: OTAA join (keys from the stack's
 * soft secure element, se-identity.h), then class C; downlinks go to the
 * app's callback, uplinks wait in a small queue until the MAC is free.
 * Compiled only when LORAMAC_NODE_DIR is set (see loramac.mk, README.md).
 * Written against the LmHandler API of LoRaMac-node v4.7.0.
 */
#include <stdbool.h>
#include <string.h>

#include "LmHandler.h"
#include "link.h"

uint32_t BoardGetRandomSeed(void); /* LoRaMac-node's board.h, not includable here */

#define QUEUE 4u
#define APP_BUFFER 242u

typedef struct {
    uint8_t fport;
    uint8_t len;
    uint8_t data[LINK_MAX_PAYLOAD];
} frame_t;

/* One MAC per image: LmHandler itself is a singleton. */
static struct {
    link_rx_fn on_rx;
    void *rx_ctx;
    bool class_c;
    frame_t queue[QUEUE];
    unsigned head, count;
    uint8_t buffer[APP_BUFFER];
} L;

static uint8_t get_battery_level(void) { return 0; /* 0: external power (LoRaWAN DevStatusAns) */ }
static float get_temperature(void) { return 25.0f; /* not used by the app uplinks */ }
static uint32_t get_random_seed(void) { return BoardGetRandomSeed(); }
static void on_mac_process(void) {}
static void on_nvm_context_change(LmHandlerNvmContextStates_t state) { (void)state; }
static void on_network_parameters_change(CommissioningParams_t *params) { (void)params; }
static void on_mac_mcps_request(LoRaMacStatus_t status, McpsReq_t *req, TimerTime_t next) { (void)status; (void)req; (void)next; }
static void on_mac_mlme_request(LoRaMacStatus_t status, MlmeReq_t *req, TimerTime_t next) { (void)status; (void)req; (void)next; }
static void on_tx_data(LmHandlerTxParams_t *params) { (void)params; }
static void on_beacon_status_change(LoRaMAcHandlerBeaconParams_t *params) { (void)params; }
#if (LMH_SYS_TIME_UPDATE_NEW_API == 1)
static void on_sys_time_update(bool synchronized, int32_t correction) { (void)synchronized; (void)correction; }
#else
static void on_sys_time_update(void) {}
#endif

static void on_join_request(LmHandlerJoinParams_t *params)
{
    if (params->Status == LORAMAC_HANDLER_ERROR) {
        LmHandlerJoin(); /* retry; the MAC spaces the attempts (duty cycle) */
        return;
    }
    (void)LmHandlerRequestClass(CLASS_C);
}

static void on_class_change(DeviceClass_t device_class) { L.class_c = device_class == CLASS_C; }

static void on_rx_data(LmHandlerAppData_t *app_data, LmHandlerRxParams_t *params)
{
    (void)params;
    /* Port 0 carries MAC commands only. */
    if (app_data != NULL && app_data->Port != 0 && L.on_rx != NULL) {
        L.on_rx(L.rx_ctx, app_data->Port, app_data->Buffer, app_data->BufferSize);
    }
}

static LmHandlerCallbacks_t callbacks = {
    .GetBatteryLevel = get_battery_level,
    .GetTemperature = get_temperature,
    .GetRandomSeed = get_random_seed,
    .OnMacProcess = on_mac_process,
    .OnNvmContextChange = on_nvm_context_change,
    .OnNetworkParametersChange = on_network_parameters_change,
    .OnMacMcpsRequest = on_mac_mcps_request,
    .OnMacMlmeRequest = on_mac_mlme_request,
    .OnJoinRequest = on_join_request,
    .OnTxData = on_tx_data,
    .OnRxData = on_rx_data,
    .OnClassChange = on_class_change,
    .OnBeaconStatusChange = on_beacon_status_change,
    .OnSysTimeUpdate = on_sys_time_update,
};

static LmHandlerParams_t params = {
    .Region = LORAMAC_REGION_EU868,
    .AdrEnable = true,
    .TxDatarate = DR_0,
    .PublicNetworkEnable = true,
    .DutyCycleEnabled = true,
    .DataBufferMaxSize = APP_BUFFER,
    .DataBuffer = L.buffer,
};

static bool lmn_joined(void *self)
{
    (void)self;
    return L.class_c && LmHandlerJoinStatus() == LORAMAC_HANDLER_SET;
}

static link_status_t lmn_send(void *self, uint8_t fport, const uint8_t *data, size_t len)
{
    frame_t *f;

    if (!lmn_joined(self)) {
        return LINK_ERR_NOT_JOINED;
    }
    if (len > LINK_MAX_PAYLOAD || fport == 0 || fport > 223) {
        return len > LINK_MAX_PAYLOAD ? LINK_ERR_TOO_LONG : LINK_ERR_ARGUMENT;
    }
    if (L.count == QUEUE) {
        return LINK_ERR_BUSY;
    }
    /* Queued: the report is built inside OnRxData, where the MAC is busy. */
    f = &L.queue[(L.head + L.count) % QUEUE];
    f->fport = fport;
    f->len = (uint8_t)len;
    memcpy(f->data, data, len);
    L.count++;
    return LINK_OK;
}

static void lmn_process(void *self)
{
    (void)self;
    LmHandlerProcess();
    if (L.count != 0 && !LmHandlerIsBusy()) {
        frame_t *f = &L.queue[L.head];
        LmHandlerAppData_t d = {f->fport, f->len, f->data};

#ifdef LMN_SEND_HAS_DELAYED_TX
        if (LmHandlerSend(&d, LORAMAC_HANDLER_UNCONFIRMED_MSG, false) == LORAMAC_HANDLER_SUCCESS) {
#else
        if (LmHandlerSend(&d, LORAMAC_HANDLER_UNCONFIRMED_MSG) == LORAMAC_HANDLER_SUCCESS) {
#endif
            L.head = (L.head + 1u) % QUEUE;
            L.count--;
        }
    }
}

static const link_ops_t lmn_ops = {lmn_joined, lmn_send, lmn_process};

link_t link_image_init(link_rx_fn on_rx, void *rx_ctx)
{
    link_t l = {&lmn_ops, NULL};

    L.on_rx = on_rx;
    L.rx_ctx = rx_ctx;
    if (LmHandlerInit(&callbacks, &params) == LORAMAC_HANDLER_SUCCESS) {
        (void)LmHandlerSetSystemMaxRxError(20);
        LmHandlerJoin();
    }
    return l;
}
