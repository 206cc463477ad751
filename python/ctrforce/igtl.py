"""OpenIGTLink on plain sockets, with pyigtl's message classes (the wire format) and none of its
threads: every message read is returned in order (pyigtl's client keeps only the latest one per
device), a corrupt message (CRC, body) is reported and skipped, and the caller decides about
reconnecting.

What ctrforce sends and expects (docs/tutorials/live.md):
- tracker: one TRANSFORM (or POSITION) per sensor and frame, all with the frame's timestamp,
  named ``Sensor<k>ToTracker`` by default; metadata ``TransformStatus = INVALID`` (or an
  all-zero rotation) marks a sensor out of the field;
- robot controller: a STRING ``Actuation`` per actuation update, ``alpha_1,..,alpha_n,beta_1,
  ..,beta_n`` (rad, m, the encoders' readings) with its timestamp.
"""

from __future__ import annotations

import math
import socket
import struct
import threading

import numpy as np
import pyigtl
from pyigtl.messages import CRC64, MessageBase

HEADER = MessageBase.IGTL_HEADER_SIZE
MAX_BODY = 64 << 20  # a larger declared body is a broken stream, not a message


class StreamError(ConnectionError):
    """The byte stream is out of step (bad header, absurd size): reconnect."""


class MalformedMessage(ValueError):
    """One message could not be read (CRC, body); the stream is still in step."""


class Stopped(Exception):
    """The reader was asked to stop while a message was half read (a peer that stalled)."""


def _read_exact(sock, n, stop=None):
    buf = bytearray()
    while len(buf) < n:
        try:
            chunk = sock.recv(n - len(buf))
        except socket.timeout:
            if not buf:
                raise
            if stop is not None and stop():
                raise Stopped(f"stopped with {len(buf)} of {n} bytes of a message read") from None
            continue  # mid-message: the rest is on its way
        if not chunk:
            if buf:
                raise ConnectionError("connection closed in the middle of a message")
            return None
        buf += chunk
    return bytes(buf)


def read_message(sock, stop=None):
    """The next message (a pyigtl message object), None at a clean end of stream. Raises
    socket.timeout when nothing arrives within the socket's timeout, MalformedMessage for one
    unreadable message (skip it) and StreamError when the stream cannot be followed. `stop`: a
    callable polled at each timeout inside a half-read message; true raises Stopped."""
    head = _read_exact(sock, HEADER, stop)
    if head is None:
        return None
    try:
        fields = MessageBase.parse_header(head)
    except (UnicodeDecodeError, struct.error) as e:
        raise StreamError(f"unreadable OpenIGTLink header ({e})") from None
    size = fields["body_size"]
    if size > MAX_BODY:
        raise StreamError(f"message '{fields['device_name']}' declares a {size}-byte body")
    body = _read_exact(sock, size, stop) if size else b""
    if body is None:
        raise ConnectionError("connection closed in the middle of a message")
    crc = struct.unpack("> Q", head[50:58])[0]
    if CRC64(body) != crc:
        raise MalformedMessage(f"{fields['message_type']} '{fields['device_name']}': CRC mismatch")
    if fields["message_type"] == "POLYDATA":  # pyigtl packs it but cannot read it (0.3.4)
        return _polydata(fields, body)
    msg = MessageBase.create_message(fields["message_type"])
    if msg is None:
        return _Unknown(fields)
    try:
        msg.unpack(fields, body)
    except Exception as e:  # pyigtl raises struct.error, ValueError, IndexError on short bodies
        raise MalformedMessage(f"{fields['message_type']} '{fields['device_name']}': {e}") from None
    return msg


def _polydata(fields, body):
    """A POLYDATA message (header version 1): points (N, 3) and the cell arrays (OpenIGTLink
    v2 POLYDATA: ten uint32 counts and sizes, then big-endian float32 points, uint32 cells)."""
    msg = pyigtl.PolyDataMessage(timestamp=fields["timestamp"], device_name=fields["device_name"])
    try:
        if fields["header_version"] > 1:
            ext, meta_head, meta_body, _ = struct.unpack("> H H I I", body[:12])
            body = body[ext : len(body) - meta_head - meta_body]
        counts = struct.unpack("> 10I", body[:40])
        npoints, at = counts[0], 40
        msg.points = np.frombuffer(body, dtype=">f4", count=3 * npoints, offset=at).reshape(npoints, 3).astype(float)
        at += 12 * npoints
        cells = []
        for size in (counts[2], counts[4], counts[6], counts[8]):
            cells.append(np.frombuffer(body, dtype=">u4", count=size // 4, offset=at).astype(np.int64))
            at += size
        msg.vertices, msg.lines, msg.polygons, msg.triangle_strips = cells
    except (struct.error, ValueError) as e:
        raise MalformedMessage(f"POLYDATA '{fields['device_name']}': {e}") from None
    return msg


class _Unknown:
    """A message type pyigtl does not know (skipped by the readers)."""

    def __init__(self, fields):
        self.message_type = fields["message_type"]
        self.device_name = fields["device_name"]
        self.timestamp = fields["timestamp"]


def send(sock, message):
    """Send one message (blocking)."""
    sock.sendall(message.pack())


def transform(position, quaternion=None, device_name="", timestamp=0.0, valid=True):
    """A TRANSFORM: translation `position` (3,), rotation from (qw, qx, qy, qz) or identity;
    valid=False sends an identity with ``TransformStatus = INVALID`` (PLUS's out-of-field)."""
    m = np.eye(4)
    if valid:
        m[:3, 3] = position
        if quaternion is not None and np.all(np.isfinite(quaternion)) and np.linalg.norm(quaternion) > 0:
            w, x, y, z = np.asarray(quaternion, float) / np.linalg.norm(quaternion)
            m[:3, :3] = [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
    msg = pyigtl.TransformMessage(m, timestamp=timestamp, device_name=device_name)
    msg.header_version = 2
    msg.metadata = {"TransformStatus": "OK" if valid else "INVALID"}
    return msg


def reading(message):
    """(position (3,), quaternion (4,) qw..qz) of a TRANSFORM or POSITION message; NaN for a
    sensor out of the field (status not OK, or an all-zero rotation)."""
    nan3, nan4 = np.full(3, math.nan), np.full(4, math.nan)
    status = getattr(message, "metadata", {}).get("TransformStatus", "OK")
    if status.upper() not in ("OK", "VALID"):
        return nan3, nan4
    if message.message_type == "POSITION":
        p = np.asarray(message.positions, float).reshape(-1)[:3]
        q = np.asarray(message.quaternions, float).reshape(-1)[:4] if message.quaternions is not None else nan4
        return p, np.array([q[3], q[0], q[1], q[2]]) if np.all(np.isfinite(q)) else nan4  # x, y, z, w -> w, x, y, z
    m = np.asarray(message.matrix, float)
    R = m[:3, :3]
    if not np.all(np.isfinite(m)) or np.allclose(R, 0.0):
        return nan3, nan4
    return m[:3, 3].copy(), _quaternion(R)


def _quaternion(R):
    """(qw, qx, qy, qz) of a rotation matrix (Shepperd)."""
    t = np.trace(R)
    if t > 0:
        s = 2 * math.sqrt(1 + t)
        return np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * math.sqrt(max(1e-300, 1 + R[i, i] - R[j, j] - R[k, k]))
    q = np.zeros(4)
    q[0] = (R[k, j] - R[j, k]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (R[j, i] + R[i, j]) / s
    q[1 + k] = (R[k, i] + R[i, k]) / s
    return q


def actuation_message(q, device_name="Actuation", timestamp=0.0):
    """STRING ``alpha_1,..,alpha_n,beta_1,..,beta_n`` (full precision)."""
    return pyigtl.StringMessage(",".join(repr(float(v)) for v in q), timestamp=timestamp, device_name=device_name)


def parse_actuation(text, tubes):
    """The 2n numbers of an actuation STRING; ValueError naming what is wrong."""
    parts = [p for p in text.replace(";", ",").split(",") if p.strip()]
    if len(parts) != 2 * tubes:
        raise ValueError(f"expected {2 * tubes} numbers alpha_1..alpha_{tubes}, beta_1..beta_{tubes}, got {len(parts)}")
    v = np.array([float(p) for p in parts])
    if not np.all(np.isfinite(v)):
        raise ValueError("non-finite actuation")
    return v


class Server:
    """An OpenIGTLink server socket: accepts any number of clients in a thread and sends each
    message to all of them; a client that cannot keep up (a 2 s send) or is gone is dropped."""

    def __init__(self, port, host="127.0.0.1"):
        self.sock = socket.create_server((host, port), reuse_port=False)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.clients = []
        self.lock = threading.Lock()
        self.connected = threading.Event()
        self._stop = False
        self._thread = threading.Thread(target=self._accept, daemon=True)
        self._thread.start()

    def _accept(self):
        while not self._stop:
            try:
                c, _ = self.sock.accept()
            except (socket.timeout, OSError):
                continue
            c.settimeout(2.0)
            c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self.lock:
                self.clients.append(c)
            self.connected.set()

    def send(self, *messages):
        """Send the messages, packed together, to every client; returns how many got them."""
        data = b"".join(m.pack() for m in messages)
        with self.lock:
            for c in list(self.clients):
                try:
                    c.sendall(data)
                except OSError:
                    self.clients.remove(c)
                    c.close()
            return len(self.clients)

    def close(self):
        """Stop accepting, close every client (they see the end of the stream) and the socket."""
        self._stop = True
        self._thread.join(timeout=1.0)
        with self.lock:
            for c in self.clients:
                try:
                    c.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                c.close()
            self.clients.clear()
        self.sock.close()


def parse_address(text, what):
    """'host:port' or 'port' -> (host, port)."""
    host, _, port = text.rpartition(":")
    try:
        p = int(port)
    except ValueError:
        raise ValueError(f"{what} '{text}': expected host:port") from None
    if not 0 < p < 65536:
        raise ValueError(f"{what} '{text}': port must be in 1..65535")
    return host or "127.0.0.1", p
