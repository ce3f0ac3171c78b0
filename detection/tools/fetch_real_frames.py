"""Fetch the real phone photographs the real-frame tests and bench read, into
``$VLP_REAL_FRAMES`` (or ``--dest``).

    VLP_REAL_FRAMES=/tmp/vlp_real_frames .venv/bin/python detection/tools/fetch_real_frames.py
    .venv/bin/python detection/tools/fetch_real_frames.py --git-dir /path/to/vlc-localization/.git --dest DIR

The frames are Luxapose's samples (lab11/vlc-localization, ``processing/samples/``), at the
commit named in ``detection/tests/real_frames.json``. That repository carries no licence,
so its images are never committed here: they are fetched where they are needed, and
checked against the git blob ids the truth file records (a changed file is refused).

Sources, tried in order: a local clone (``--git-dir``, read with ``git show``), then
GitHub's raw file URLs at the pinned commit (a machine without that network access needs
the clone; ``make real-frames GIT_DIR=...`` passes it on).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import urllib.request
from pathlib import Path

TRUTH = Path(__file__).resolve().parents[1] / "tests" / "real_frames.json"
RAW_URL = "https://raw.githubusercontent.com/{repository}/{commit}/{folder}/{name}"
TIMEOUT_S = 30.0


def git_blob_id(data: bytes) -> str:
    """The id git gives a file of these bytes (SHA-1 of ``blob <size>\\0`` and the bytes)."""
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def from_git(git_dir: str, commit: str, path: str) -> bytes:
    done = subprocess.run(
        ["git", "--git-dir", git_dir, "show", f"{commit}:{path}"], capture_output=True, check=False, timeout=60
    )
    if done.returncode != 0:
        # The pinned commit may be missing from a shallow snapshot: its newest one holds the same blobs.
        done = subprocess.run(
            ["git", "--git-dir", git_dir, "show", f"HEAD:{path}"], capture_output=True, check=False, timeout=60
        )
    if done.returncode != 0:
        raise OSError(done.stderr.decode(errors="replace").strip() or f"git show {path} failed")
    return done.stdout


def from_url(url: str) -> bytes:
    with urllib.request.urlopen(url, timeout=TIMEOUT_S) as response:  # noqa: S310 (a fixed https URL)
        return response.read()


def fetch(dest: Path, git_dir: str | None = None, stream=sys.stdout) -> list[Path]:
    """Every frame of the truth file in ``dest`` (those already there and intact are kept)."""
    truth = json.loads(TRUTH.read_text(encoding="utf-8"))
    source = truth["source"]
    dest.mkdir(parents=True, exist_ok=True)
    written = []
    for frame in truth["frames"]:
        target = dest / frame["name"]
        if target.is_file() and git_blob_id(target.read_bytes()) == frame["git_blob"]:
            written.append(target)
            continue
        path = f"{source['folder']}/{frame['name']}"
        errors = []
        data = None
        attempts = []
        if git_dir:
            attempts.append(("git " + git_dir, lambda p=path: from_git(git_dir, source["commit"], p)))
        url = RAW_URL.format(name=frame["name"], **source)
        attempts.append((url, lambda u=url: from_url(u)))
        for where, get in attempts:
            try:
                data = get()
            except (OSError, subprocess.SubprocessError) as exc:
                errors.append(f"{where}: {exc}")
                continue
            if git_blob_id(data) != frame["git_blob"]:
                errors.append(f"{where}: not the recorded file (git blob {git_blob_id(data)})")
                data = None
                continue
            break
        if data is None:
            raise SystemExit(f"{frame['name']}: could not be fetched:\n  " + "\n  ".join(errors))
        target.write_bytes(data)
        print(f"{target} ({len(data)} bytes)", file=stream)
        written.append(target)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dest", default=os.environ.get("VLP_REAL_FRAMES"), help="folder (default $VLP_REAL_FRAMES)")
    parser.add_argument("--git-dir", help="a local clone of lab11/vlc-localization (its .git folder)")
    args = parser.parse_args(argv)
    if not args.dest:
        parser.error("name the folder with --dest or VLP_REAL_FRAMES")
    frames = fetch(Path(args.dest), args.git_dir)
    print(f"{len(frames)} frames in {args.dest}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
