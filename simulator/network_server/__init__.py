"""The virtual network server: a stand-in for ChirpStack and the lab's nodes.

It speaks ChirpStack v4's MQTT integration (``application/{app}/device/{eui}/command/down``
in, protobuf-JSON events out, built with the ``chirpstack-api`` messages), simulates one
class C gateway per application (RX2 air time, optional duty-cycle enforcement) and
answers each downlink with ``txack`` and the node's fPort 2 report. The nodes are
``node.VirtualNode``, a Python stand-in for the firmware's configuration logic that
the virtual-testbed work will replace with the firmware's host library.

Run: ``python -m simulator.network_server --mqtt-url mqtt://127.0.0.1:1883``.
It needs no Django; the platform's codec and air-time modules are pure Python.
"""
