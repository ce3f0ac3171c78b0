#!/usr/bin/env python3
"""ctypes smoke check of libvlpfw.so: the ABI the virtual testbed relies on.

usage: smoke_ctypes.py <libvlpfw.so> <wire_vectors_v1.json>
Loads the library, checks the ABI version and struct size, feeds the
thesis's PWM vector and the fall-through vector from the vectors file, and
compares the fPort 2 reports with the report vectors. Prints
"N passed, M failed" and exits non-zero on any failure.
"""
import ctypes
import json
import sys


class Signal(ctypes.Structure):
    """Mirror of vlp_host_signal_t (src/hostlib/vlp_host.h)."""

    _fields_ = [
        ("struct_size", ctypes.c_uint32),
        ("modulation", ctypes.c_uint8),
        ("mux", ctypes.c_uint8),
        ("level_pct", ctypes.c_uint8),
        ("pb12_hiz", ctypes.c_uint8),
        ("phase_deg", ctypes.c_uint16),
        ("psc", ctypes.c_uint16),
        ("arr", ctypes.c_uint16),
        ("ccr", ctypes.c_uint16),
        ("table_len", ctypes.c_uint16),
        ("table_cycles", ctypes.c_uint16),
        ("frequency_hz", ctypes.c_uint32),
        ("achieved_mhz", ctypes.c_uint32),
        ("duty_permyriad", ctypes.c_uint32),
        ("sample_rate_hz", ctypes.c_uint32),
        ("clock_hz", ctypes.c_uint32),
    ]


def load(path):
    lib = ctypes.CDLL(path)
    lib.vlp_host_abi_version.restype = ctypes.c_uint32
    lib.vlp_host_signal_size.restype = ctypes.c_uint32
    lib.vlp_host_node_new.restype = ctypes.c_void_p
    lib.vlp_host_node_new.argtypes = [ctypes.c_uint32, ctypes.c_int]
    lib.vlp_host_node_free.argtypes = [ctypes.c_void_p]
    lib.vlp_host_downlink.restype = ctypes.c_int
    lib.vlp_host_downlink.argtypes = [ctypes.c_void_p, ctypes.c_uint8, ctypes.c_char_p, ctypes.c_size_t,
                                      ctypes.c_char_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_size_t)]
    lib.vlp_host_signal.argtypes = [ctypes.c_void_p, ctypes.POINTER(Signal)]
    lib.vlp_host_read_trace.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    return lib


def main():
    lib = load(sys.argv[1])
    vectors = json.load(open(sys.argv[2]))
    down = {c["name"]: c["hex"] for c in vectors["downlink_light_config"]["valid"] +
            vectors["downlink_light_config"]["invalid"]}
    reports = {c["name"]: c["hex"] for c in vectors["uplink_config_report"]["valid"]}
    passed = failed = 0

    def check(ok, what):
        nonlocal passed, failed
        print(("ok   " if ok else "FAIL ") + what)
        passed, failed = passed + bool(ok), failed + (not ok)

    check(lib.vlp_host_abi_version() == 1, "ABI version 1")
    check(lib.vlp_host_signal_size() == ctypes.sizeof(Signal), "vlp_host_signal_t layout matches ctypes")

    def feed(node, name):
        payload = bytes.fromhex(down[name])
        out = ctypes.create_string_buffer(16)
        n = ctypes.c_size_t(0)
        res = lib.vlp_host_downlink(node, 10, payload, len(payload), out, len(out), ctypes.byref(n))
        return res, out.raw[: n.value].hex()

    node = lib.vlp_host_node_new(0, 1)
    res, rep = feed(node, "thesis PWM 100 Hz 50 %")
    check(res == 0 and rep == reports["applied PWM 100.000 Hz 50 %"], f"PWM 100 Hz 50 % -> report {rep}")
    sig = Signal()
    lib.vlp_host_signal(node, ctypes.byref(sig))
    check(sig.modulation == 1 and sig.mux == 0 and sig.achieved_mhz == 100000 and sig.duty_permyriad == 5000
          and sig.pb12_hiz == 1, f"signal: PWM PSC {sig.psc} ARR {sig.arr} CCR {sig.ccr}")
    lib.vlp_host_node_free(node)

    node = lib.vlp_host_node_new(0, 1)
    res, rep = feed(node, "sine as PWM-sized payload (the thesis's fall-through)")
    check(res == 1 and rep == reports["bad length, kept the default sine"], f"fall-through rejected -> {rep}")
    buf = ctypes.create_string_buffer(4096)
    lib.vlp_host_read_trace(node, buf, len(buf))
    check(b"LGHT_PARSER: Rejected: bad_length (length)" in buf.value, "trace reached Python")
    lib.vlp_host_node_free(node)

    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
