"""The board's parameter path, host side: device keys, provisioning, signed parameter sets.

A board takes a parameter set only in maintenance, only when its HMAC-SHA256 tag is the device key's,
and only when its version is above the one it runs (firmware/platform/posix/param_rx.h). This module
makes what it takes:

    python -m dualarm_vdc.board new-key KEYFILE             a 32-byte device key (random, mode 0600)
    python -m dualarm_vdc.board provision ELF KEYFILE -o OUT the image with the key in its .device_key section
    python -m dualarm_vdc.board key-blob KEYFILE -o OUT      the section's bytes alone (to flash at its address)
    python -m dualarm_vdc.board sign PARAMS KEYFILE --version N -o OUT   a signed set

The signed set: header (magic "VDCS", format 1, key id, version, file length; 16 bytes, little-endian),
the parameter file, then HMAC-SHA256(key, header || file). Key provisioning and rotation: docs/targets.md.
"""
from __future__ import annotations

import argparse
import hashlib
import hmac
import os
import pathlib
import secrets
import shutil
import struct
import subprocess
import sys

MAGIC = 0x53434456            # "VDCS"
FORMAT = 1
HEAD = 16
TAG = 32
KEY_MAGIC = 0x3159454B        # "KEY1"
KEY_MAX = 64
KEY_MIN = 16
ID_PARAM_DATA, ID_PARAM_END, ID_PARAM_ACK, ID_PARAM_MSG, ID_PARAM_MAINT = 0x7E0, 0x7E1, 0x7E2, 0x7E3, 0x7E4
CHUNK = 6
# PARAM_ACK's Code (param_rx.h: prx_code_t)
CODES = {0: "accepted", 1: "chunks missing", 2: "file refused", 3: "configuration refused",
         4: "not in maintenance", 5: "bad tag", 6: "not newer (a replay)", 7: "maintenance granted",
         8: "maintenance refused", 9: "no key provisioned", 10: "maintenance left"}


def new_key(path: pathlib.Path, n: int = 32) -> bytes:
    key = secrets.token_bytes(n)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(key)
    return key


def read_key(path: pathlib.Path) -> bytes:
    key = pathlib.Path(path).read_bytes()
    if not KEY_MIN <= len(key) <= KEY_MAX or key == b"\xff" * len(key):
        raise ValueError(f"{path}: a device key is {KEY_MIN} to {KEY_MAX} bytes, not all 0xFF ({len(key)} bytes)")
    return key


def key_blob(key: bytes) -> bytes:
    """The .device_key section's bytes: magic, length, the key padded with 0xFF (erased flash) to 64 bytes."""
    return struct.pack("<II", KEY_MAGIC, len(key)) + key + b"\xff" * (KEY_MAX - len(key))


def provision(elf: pathlib.Path, key: bytes, out: pathlib.Path, objcopy: str = "arm-none-eabi-objcopy") -> None:
    """A copy of the image with the key in its .device_key section (the section keeps its address and size)."""
    blob = pathlib.Path(str(out) + ".key-section")
    blob.write_bytes(key_blob(key))
    try:
        if pathlib.Path(elf).resolve() != pathlib.Path(out).resolve():
            shutil.copyfile(elf, out)
        r = subprocess.run([objcopy, "--update-section", f".device_key={blob}", str(out)], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"objcopy could not write the key into {out}: {r.stderr.strip()}")
    finally:
        blob.unlink(missing_ok=True)


def sign(file: bytes, key: bytes, version: int, key_id: int = 0) -> bytes:
    if not 1 <= version <= 0xFFFFFFFF:
        raise ValueError("a set's version is 1 ... 2^32 - 1 (0 is the board's 'none accepted')")
    head = struct.pack("<IHHII", MAGIC, FORMAT, key_id, version, len(file))
    return head + file + hmac.new(key, head + file, hashlib.sha256).digest()


def frame(fid: int, data: bytes) -> str:
    """One classic CAN frame as an slcan line."""
    return f"t{fid:03X}{len(data)}{data.hex().upper()}\r"


def maint_line(enter: bool = True) -> str:
    return frame(ID_PARAM_MAINT, bytes([1 if enter else 0]) + bytes(7))


def set_lines(signed: bytes, length: int | None = None) -> str:
    """The signed set as PARAM_DATA lines (chunk index u16 LE, 6 bytes), then PARAM_END with its length."""
    out = []
    for k in range(0, len(signed), CHUNK):
        out.append(frame(ID_PARAM_DATA, (k // CHUNK).to_bytes(2, "little") + signed[k:k + CHUNK].ljust(CHUNK, b"\0")))
    out.append(frame(ID_PARAM_END, (len(signed) if length is None else length).to_bytes(4, "little") + bytes(4)))
    return "".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("new-key", help="a random 32-byte device key")
    p.add_argument("key")
    p = sub.add_parser("provision", help="the image with the key in its .device_key section")
    p.add_argument("elf")
    p.add_argument("key")
    p.add_argument("-o", "--out", required=True)
    p = sub.add_parser("key-blob", help="the .device_key section's bytes")
    p.add_argument("key")
    p.add_argument("-o", "--out", required=True)
    p = sub.add_parser("sign", help="a signed parameter set")
    p.add_argument("params")
    p.add_argument("key")
    p.add_argument("--version", type=int, required=True, help="above the version the board runs (1 ... 2^32 - 1)")
    p.add_argument("--key-id", type=int, default=0, help="which key signed it (informational; 0 ... 65535)")
    p.add_argument("-o", "--out", required=True)
    a = ap.parse_args(argv)
    try:
        if a.cmd == "new-key":
            if pathlib.Path(a.key).exists():
                raise ValueError(f"{a.key} exists: a key is never overwritten")
            new_key(pathlib.Path(a.key))
        elif a.cmd == "provision":
            provision(pathlib.Path(a.elf), read_key(a.key), pathlib.Path(a.out))
        elif a.cmd == "key-blob":
            pathlib.Path(a.out).write_bytes(key_blob(read_key(a.key)))
        else:
            pathlib.Path(a.out).write_bytes(sign(pathlib.Path(a.params).read_bytes(), read_key(a.key), a.version, a.key_id))
    except (ValueError, OSError, RuntimeError) as e:
        print(f"board: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
