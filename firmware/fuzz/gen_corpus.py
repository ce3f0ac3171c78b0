#!/usr/bin/env python3
"""Seed corpora for the fuzz targets, generated from the golden vectors.

usage: gen_corpus.py <wire_vectors_v1.json> <out dir>
Writes <out>/seeds-fuzz_downlink/ (every hex payload of the file) and
<out>/seeds-fuzz_console/ (the console line for every downlink vector,
plus the other commands). Nothing is hand-copied: rerun when the file changes.
"""
import json
import pathlib
import shutil
import sys


def console_line(b: bytes) -> str:
    if not b:
        return ""
    f = int.from_bytes(b[1:5], "big") if len(b) >= 5 else 0
    if b[0] == 0:
        return "off"
    if b[0] == 1 and len(b) >= 6:
        return f"pwm {f} {b[5]}"
    if b[0] == 2 and len(b) >= 8:
        return f"sin {f} {b[5]} {int.from_bytes(b[6:8], 'big')}"
    return f"pwm {f}"


def main() -> int:
    vectors = json.loads(pathlib.Path(sys.argv[1]).read_text())
    out = pathlib.Path(sys.argv[2])
    down = out / "seeds-fuzz_downlink"
    con = out / "seeds-fuzz_console"
    for d in (down, con):
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
    n = 0
    for section in ("downlink_light_config", "uplink_config_report", "uplink_alive"):
        for kind in ("valid", "invalid"):
            for i, case in enumerate(vectors[section][kind]):
                payload = bytes.fromhex(case["hex"])
                (down / f"{section}-{kind}-{i:02d}").write_bytes(payload)
                if section == "downlink_light_config":
                    (con / f"{kind}-{i:02d}").write_text(console_line(payload) + "\r\n")
                n += 1
    for i, extra in enumerate(["status\r\n", "help\n", "pwm 500 50\rsin 1000 100 0\r\n", "off\b\bff\r"]):
        (con / f"extra-{i}").write_text(extra)
    print(f"fuzz seeds: {n} payloads from {sys.argv[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
