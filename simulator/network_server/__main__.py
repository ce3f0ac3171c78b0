"""``python -m simulator.network_server``: run the virtual network server until SIGTERM."""

from __future__ import annotations

import argparse
import logging
import signal
import threading

from simulator.network_server.server import Settings, VirtualNetworkServer


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m simulator.network_server", description=__doc__)
    parser.add_argument("--mqtt-url", default="mqtt://127.0.0.1:1883")
    parser.add_argument("--region", default="EU868")
    parser.add_argument("--data-rate", type=int, default=0, help="RX2 data rate of the gateways (EU868 DR0 = SF12).")
    parser.add_argument("--airtime-scale", type=float, default=1.0, help="1 = real LoRa air time, 0 = instant.")
    parser.add_argument("--report-delay", type=float, default=0.2, help="Seconds from a downlink to the report.")
    parser.add_argument("--alive-interval", type=float, default=60.0, help="Seconds between alive uplinks (0: none).")
    parser.add_argument("--enforce-duty-cycle", action="store_true", help="Refuse downlinks over the duty cycle.")
    parser.add_argument(
        "--device", action="append", default=[], metavar="APPLICATION:DEVEUI", help="A node that exists at start."
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    devices = {}
    for item in args.device:
        application_id, _, dev_eui = item.rpartition(":")
        if application_id and dev_eui:
            devices[dev_eui.lower()] = application_id
    server = VirtualNetworkServer(
        args.mqtt_url,
        Settings(
            region=args.region,
            data_rate=args.data_rate,
            airtime_scale=args.airtime_scale,
            report_delay_s=args.report_delay,
            alive_interval_s=args.alive_interval,
            enforce_duty_cycle=args.enforce_duty_cycle,
        ),
        devices,
    ).start()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    while not stop.wait(0.5):
        pass
    server.stop()


if __name__ == "__main__":
    main()
