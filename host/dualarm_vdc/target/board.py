"""The board's parameter path, host side: device keys, provisioning, signed parameter sets.

A board takes a parameter set only in maintenance, only when its HMAC-SHA256 tag is the device key's,
and only when its version is above the one it runs (firmware/platform/posix/param_rx.h). This module
makes what it takes:

    dualarm-vdc board new-key KEYFILE             a 32-byte device key (random, mode 0600)
    dualarm-vdc board provision ELF KEYFILE -o OUT the image with the key in its .device_key section
    dualarm-vdc board key-blob KEYFILE -o OUT      the section's bytes alone (to flash at its address)
    dualarm-vdc board sign PARAMS KEYFILE --version N -o OUT   a signed set
    dualarm-vdc board store-image SIGNED --target T -o OUT   the record store's two sectors with
                                                            that set, to flash at the store's address
and `dualarm-vdc board-send` sends a set to a board over python-can (target/can_params.py).

The record store (firmware/targets/common/flash_store.h, board_store.h) keeps the accepted set and the
learnt state in two flash sectors; the board boots from its newest valid record. store_record, store_read
and store-image write and read it as the firmware does (an independent implementation of its format).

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
# the record store (flash_store.h): per target, its address and the size of each of its two sectors
STORE = {"cortex-m4": (0x003D0000, 0x10000), "cortex-m3": (0x003D0000, 0x10000), "cortex-m7": (0x003D0000, 0x10000), "stm32f405": (0x080C0000, 0x20000)}
FS_MAGIC, FS_DONE, FS_HEAD = 0x46434456, 0x454E4F44, 16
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


def data_lines(signed: bytes) -> str:
    """The signed set as PARAM_DATA lines (chunk index u16 LE, 6 bytes, the last padded with zeros)."""
    return "".join(frame(ID_PARAM_DATA, (k // CHUNK).to_bytes(2, "little") + signed[k:k + CHUNK].ljust(CHUNK, b"\0"))
                   for k in range(0, len(signed), CHUNK))


def end_line(length: int) -> str:
    return frame(ID_PARAM_END, length.to_bytes(4, "little") + bytes(4))


def set_lines(signed: bytes) -> str:
    """The signed set as the board takes it in maintenance: its PARAM_DATA lines, then PARAM_END."""
    return data_lines(signed) + end_line(len(signed))


# ------------------------------------------------------------------ the record store (flash_store.h)
def board_record(signed: bytes, state: bytes = b"") -> bytes:
    """The PIL image's record (board_store.h): set length, the signed set, state length, the learnt state."""
    return struct.pack("<I", len(signed)) + signed + struct.pack("<I", len(state)) + state


def store_sector(payload: bytes, seq: int, size: int) -> bytes:
    """One sector holding a committed record of payload with serial number seq (erased bytes 0xFF)."""
    import zlib
    n = len(payload)
    padded = payload + b"\xff" * (-n % 4)
    body = struct.pack("<IIII", FS_MAGIC, seq, n, zlib.crc32(payload)) + padded + struct.pack("<I", FS_DONE)
    if len(body) > size:
        raise ValueError(f"a record of {n} bytes does not fit a sector of {size}")
    return body + b"\xff" * (size - len(body))


def store_image(payload: bytes, size: int, seq: int = 1) -> bytes:
    """Both sectors: the record in the first, the second erased."""
    return store_sector(payload, seq, size) + b"\xff" * size


def _sector_record(sec: bytes):
    import zlib
    if len(sec) < FS_HEAD + 4:
        return None
    magic, seq, n, crc = struct.unpack_from("<IIII", sec, 0)
    words = (n + 3) // 4
    if magic != FS_MAGIC or n > len(sec) - FS_HEAD - 4:
        return None
    if struct.unpack_from("<I", sec, FS_HEAD + 4 * words)[0] != FS_DONE:
        return None
    payload = sec[FS_HEAD:FS_HEAD + n]
    return (seq, payload) if zlib.crc32(payload) == crc else None


def store_read(image: bytes, size: int):
    """The newest valid record of a store's two sectors as (sector, seq, payload), or None (as
    flash_store_load: serial number arithmetic on seq)."""
    r = [_sector_record(image[i * size:(i + 1) * size]) for i in (0, 1)]
    if r[0] and r[1]:
        d = (r[1][0] - r[0][0]) & 0xFFFFFFFF
        i = 1 if 0 < d < 0x80000000 else 0
    elif r[0] or r[1]:
        i = 0 if r[0] else 1
    else:
        return None
    return i, r[i][0], r[i][1]


def split_record(payload: bytes):
    """A board record's (signed set, learnt state), or None when it is not one."""
    if len(payload) < 8:
        return None
    n = struct.unpack_from("<I", payload, 0)[0]
    if n > len(payload) - 8:
        return None
    m = struct.unpack_from("<I", payload, 4 + n)[0]
    if m != len(payload) - 8 - n:
        return None
    return payload[4:4 + n], payload[8 + n:]



def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("new-key", help="a random 32-byte device key")
    p.add_argument("key")
    p = sub.add_parser("provision", help="the image with the key in its .device_key section")
    p.add_argument("elf")
    p.add_argument("key")
    p.add_argument("-o", "--out", required=True, help="the file to write")
    p = sub.add_parser("key-blob", help="the .device_key section's bytes")
    p.add_argument("key")
    p.add_argument("-o", "--out", required=True, help="the file to write")
    p = sub.add_parser("sign", help="a signed parameter set")
    p.add_argument("params")
    p.add_argument("key")
    p.add_argument("--version", type=int, required=True, help="above the version the board runs (1 ... 2^32 - 1)")
    p.add_argument("--key-id", type=int, default=0, help="which key signed it (informational; 0 ... 65535)")
    p.add_argument("-o", "--out", required=True, help="the file to write")
    p = sub.add_parser("store-image", help="the record store's two sectors holding a signed set (to flash at the "
                                           "store's address: 0x003D0000 on MPS2, 0x080C0000 on the STM32F405)")
    p.add_argument("signed", help="a signed set (board sign)")
    p.add_argument("--target", choices=sorted(STORE), required=True,
                   help="the image the store is for (its flash address and sector size)")
    p.add_argument("-o", "--out", required=True, help="the file to write")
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
        elif a.cmd == "store-image":
            signed = pathlib.Path(a.signed).read_bytes()
            if len(signed) < HEAD + TAG or struct.unpack_from("<I", signed, 0)[0] != MAGIC:
                raise ValueError(f"{a.signed} is not a signed set (board sign)")
            pathlib.Path(a.out).write_bytes(store_image(board_record(signed), STORE[a.target][1]))
        else:
            pathlib.Path(a.out).write_bytes(sign(pathlib.Path(a.params).read_bytes(), read_key(a.key), a.version, a.key_id))
    except (ValueError, OSError, RuntimeError) as e:
        print(f"board: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
