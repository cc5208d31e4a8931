"""ATI Net F/T's raw data transfer (RDT) over UDP: the sensor's side (the cell's wrist sensors and the
table's load cell) and the client's (the Franka link).

The protocol (ATI Net F/T manual, "UDP Interface Using RDT"), all fields in network byte order:
- a request to the sensor's port 49152: uint16 command_header 0x1234, uint16 command, uint32 sample_count
  (0: without end). Commands: 0x0000 stop streaming, 0x0002 start high-speed real-time streaming;
- each record from the sensor: uint32 rdt_sequence (one per record sent), uint32 ft_sequence (the sensor's
  own sample counter), uint32 status (0: healthy), int32 Fx, Fy, Fz, Tx, Ty, Tz in counts: a force in N is
  counts / counts_per_force, a torque in N m is counts / counts_per_torque (the sensor's configuration; the
  cell's sensors use 1,000,000 for both, the Net F/T's default).
In the cell, ft_sequence is the physics step the record is of, so that a client can pair it with the
robots' states.
"""
from __future__ import annotations

import socket
import struct

import numpy as np

PORT = 49152
HEADER = 0x1234
CMD_STOP, CMD_START = 0x0000, 0x0002
REQUEST = struct.Struct(">HHI")
RECORD = struct.Struct(">III6i")
SEQ = struct.Struct(">I")               # a record's first field: rdt_sequence
COUNTS = 1_000_000.0
STATUS_OK = 0


class NetFTError(RuntimeError):
    pass


def encode(rdt_seq: int, ft_seq: int, status: int, wrench, counts_per_force: float = COUNTS,
           counts_per_torque: float = COUNTS) -> bytes:
    """One RDT record; each value saturates at the int32 range (a sensor's counts do)."""
    w = np.asarray(wrench, float)
    c = np.concatenate([w[:3] * counts_per_force, w[3:] * counts_per_torque])
    c = np.clip(np.nan_to_num(c, nan=0.0), -2 ** 31, 2 ** 31 - 1).round().astype(np.int64)
    return RECORD.pack(rdt_seq & 0xFFFFFFFF, ft_seq & 0xFFFFFFFF, status & 0xFFFFFFFF, *(int(v) for v in c))


def decode(data: bytes, counts_per_force: float = COUNTS, counts_per_torque: float = COUNTS):
    """(rdt_sequence, ft_sequence, status, wrench (6,) [N, N m]); NetFTError if it is not a record."""
    if len(data) != RECORD.size:
        raise NetFTError(f"an RDT record is {RECORD.size} bytes, not {len(data)}")
    rdt, ft, status, fx, fy, fz, tx, ty, tz = RECORD.unpack(data)
    return rdt, ft, status, np.array((fx / counts_per_force, fy / counts_per_force, fz / counts_per_force,
                                      tx / counts_per_torque, ty / counts_per_torque, tz / counts_per_torque))


class Sensor:
    """A Net F/T's UDP side: it answers start and stop requests and sends each record given to `publish`
    to the clients streaming from it."""

    def __init__(self, host: str, port: int = PORT):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.host, self.port = host, port
        self.clients: dict = {}          # address: records still to send (None: without end)
        self.rdt = 0
        self.bad_requests = 0

    def poll(self) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(64)
            except BlockingIOError:
                return
            if len(data) != REQUEST.size:
                self.bad_requests += 1
                continue
            header, cmd, count = REQUEST.unpack(data)
            if header != HEADER:
                self.bad_requests += 1
            elif cmd == CMD_START:
                self.clients[addr] = count or None
            elif cmd == CMD_STOP:
                self.clients.pop(addr, None)
            else:
                self.bad_requests += 1

    def publish(self, ft_seq: int, wrench, status: int = STATUS_OK) -> None:
        self.poll()
        for addr in list(self.clients):
            self.rdt += 1
            try:
                self.sock.sendto(encode(self.rdt, ft_seq, status, wrench), addr)
            except OSError:
                self.clients.pop(addr, None)
                continue
            left = self.clients[addr]
            if left is not None:
                if left <= 1:
                    del self.clients[addr]
                else:
                    self.clients[addr] = left - 1

    def close(self) -> None:
        self.sock.close()


class Client:
    """Streaming from one Net F/T: `start` asks for records without end; `newest` drains what has come and
    returns the newest record (or None), counting the records seen and those the sequence skipped."""

    def __init__(self, host: str, port: int = PORT, counts_per_force: float = COUNTS,
                 counts_per_torque: float = COUNTS):
        self.addr = (host, port)
        self.cpf, self.cpt = counts_per_force, counts_per_torque
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.setblocking(False)
        self.last = None                 # (rdt, ft, status, wrench)
        self.last_rdt = None
        self.records = self.skipped = self.malformed = 0

    def start(self) -> None:
        self.sock.sendto(REQUEST.pack(HEADER, CMD_START, 0), self.addr)

    def stop(self) -> None:
        try:
            self.sock.sendto(REQUEST.pack(HEADER, CMD_STOP, 0), self.addr)
        except OSError:
            pass

    def newest(self):
        """Drain the socket; decode only the newest record (the others are counted by their sequence)."""
        data = None
        recv = self.sock.recv
        while True:
            try:
                d = recv(64)
            except BlockingIOError:
                break
            if len(d) != RECORD.size:
                self.malformed += 1
                continue
            rdt = SEQ.unpack_from(d)[0]
            if self.last_rdt is not None and rdt > self.last_rdt + 1:
                self.skipped += rdt - self.last_rdt - 1
            self.last_rdt = rdt
            self.records += 1
            data = d
        if data is None:
            return None
        self.last = decode(data, self.cpf, self.cpt)
        return self.last

    def close(self) -> None:
        self.stop()
        self.sock.close()
