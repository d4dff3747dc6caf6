#!/usr/bin/env python3
"""A minimal WebSocket client (standard library only) that docker/test.sh drives against the containers.

  ws_probe.py session  URL ROOM            hello -> welcome, ping -> pong, a pose frame -> snapshots that ack it, bye -> close 1000
  ws_probe.py hold     URL ROOM [READY]    hello -> welcome, touch READY, then wait for the server to close; prints the close code
  ws_probe.py redirect URL1 URL2 ROOM      hello to URL1 (claims ROOM there), hello to URL2 -> redirect {url};
                                           follow it: hello there -> welcome that lists the first user as a peer
Prints what it saw; exits 0 when the scenario held, 1 otherwise.
"""
import base64
import json
import os
import socket
import struct
import sys
import time
from urllib.parse import urlparse

TIMEOUT = 10.0


class Closed(Exception):
    def __init__(self, code, reason):
        super().__init__(f"closed {code} {reason!r}")
        self.code, self.reason = code, reason


class WebSocket:
    def __init__(self, url):
        u = urlparse(url)
        if u.scheme != "ws":
            raise ValueError(f"only ws:// URLs: {url}")
        self.sock = socket.create_connection((u.hostname, u.port or 80), timeout=TIMEOUT)
        key = base64.b64encode(os.urandom(16)).decode()
        path = u.path or "/"
        req = (f"GET {path} HTTP/1.1\r\nHost: {u.hostname}:{u.port or 80}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n")
        self.sock.sendall(req.encode())
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("connection closed during the handshake")
            self.buf += chunk
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        status = head.split(b"\r\n", 1)[0].decode()
        if " 101 " not in status + " ":
            raise ConnectionError(f"handshake refused: {status}")

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("connection closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def send(self, payload, opcode=None):
        if isinstance(payload, str):
            payload, opcode = payload.encode(), opcode or 1
        opcode = opcode or 2
        mask = os.urandom(4)
        n = len(payload)
        if n < 126:
            header = struct.pack("!BB", 0x80 | opcode, 0x80 | n)
        elif n < 65536:
            header = struct.pack("!BBH", 0x80 | opcode, 0x80 | 126, n)
        else:
            header = struct.pack("!BBQ", 0x80 | opcode, 0x80 | 127, n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(header + mask + masked)

    def send_json(self, obj):
        self.send(json.dumps(obj))

    def recv(self):
        """Next text (str) or binary (bytes) message; answers pings; raises Closed on a close frame."""
        message, first_opcode = b"", None
        while True:
            b0, b1 = self._read(2)
            opcode, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                n = struct.unpack("!H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack("!Q", self._read(8))[0]
            mask = self._read(4) if b1 & 0x80 else None
            data = self._read(n)
            if mask:
                data = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
            if opcode == 8:
                code = struct.unpack("!H", data[:2])[0] if len(data) >= 2 else 1005
                try:
                    self.send(data[:2], opcode=8)
                except OSError:
                    pass
                raise Closed(code, data[2:].decode(errors="replace"))
            if opcode == 9:
                self.send(data, opcode=10)
                continue
            if opcode == 10:
                continue
            if opcode in (1, 2):
                first_opcode = opcode
            message += data
            if b0 & 0x80:
                return message.decode() if first_opcode == 1 else message

    def recv_json(self, want=None, deadline=TIMEOUT):
        """Next JSON message (of type `want` when given), skipping binary snapshots."""
        end = time.monotonic() + deadline
        while time.monotonic() < end:
            m = self.recv()
            if isinstance(m, str):
                j = json.loads(m)
                if want is None or j.get("type") in want:
                    return j
        raise TimeoutError(f"no {want} within {deadline}s")

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


def hello(room, name, avatar=""):
    return {"type": "hello", "protocol": 1, "name": name, "room": room, "avatar": avatar}


def pose_frame(seq):
    # Head at 1.6 m looking ahead, hands at the sides (PROTOCOL.md 4.1).
    head = (0.0, 1.6, 0.0, 0.0, 0.0, 0.0, 1.0)
    left = (-0.25, 1.0, -0.1, 0.0, 0.0, 0.0, 1.0)
    right = (0.25, 1.0, -0.1, 0.0, 0.0, 0.0, 1.0)
    return struct.pack("<BBHI7f7f7f4B", 1, 7, seq, int(time.time() * 1000) & 0xFFFFFFFF, *head, *left, *right, 0, 0, 0, 0)


def session(url, room):
    ws = WebSocket(url)
    ws.send_json(hello(room, "probe"))
    w = ws.recv_json({"welcome", "error", "redirect"})
    if w.get("type") != "welcome":
        print(f"session: expected welcome, got {w}")
        return 1
    print(f"session: welcome id {w['id']} room {w['room']} tick_rate {w['tick_rate']}")
    ws.send_json({"type": "ping", "t": 42.5})
    p = ws.recv_json({"pong", "error"})
    if p.get("type") != "pong" or p.get("t") != 42.5:
        print(f"session: expected pong t 42.5, got {p}")
        return 1
    print(f"session: pong server_time {p['server_time']}")
    seq = 7
    ws.send(pose_frame(seq))
    end, snapshots = time.monotonic() + TIMEOUT, 0
    while time.monotonic() < end:
        m = ws.recv()
        if isinstance(m, str):
            j = json.loads(m)
            if j.get("type") == "error":
                print(f"session: error after the pose frame: {j}")
                return 1
            continue
        if len(m) < 8 or m[0] != 2:
            print(f"session: unexpected binary frame kind {m[0] if m else None}")
            return 1
        snapshots += 1
        count, tick = struct.unpack_from("<HI", m, 2)
        off = 8
        for _ in range(count):
            uid, ack, bones = struct.unpack_from("<IHB", m, off)
            if uid == w["id"] and ack == seq:
                print(f"session: snapshot tick {tick} acks pose seq {seq} ({bones} bones) after {snapshots} snapshots")
                ws.send_json({"type": "bye"})
                try:
                    while True:
                        ws.recv()
                except Closed as c:
                    print(f"session: bye -> close {c.code}")
                    return 0 if c.code == 1000 else 1
            off += 44 + 4 * bones
    print(f"session: no snapshot acked the pose frame ({snapshots} snapshots)")
    return 1


def hold(url, room, ready=None):
    ws = WebSocket(url)
    ws.send_json(hello(room, "holder"))
    w = ws.recv_json({"welcome", "error", "redirect"})
    if w.get("type") != "welcome":
        print(f"hold: expected welcome, got {w}")
        return 1
    print(f"hold: welcome id {w['id']} room {w['room']}", flush=True)
    if ready:
        open(ready, "w").close()
    ws.sock.settimeout(60)
    try:
        while True:
            ws.recv()
    except Closed as c:
        print(f"hold: server closed with {c.code} {c.reason!r}")
        return 0 if c.code == 1001 else 1
    except (ConnectionError, OSError) as e:
        print(f"hold: connection ended without a close frame: {e}")
        return 1


def redirect(url1, url2, room):
    first = WebSocket(url1)
    first.send_json(hello(room, "first"))
    w1 = first.recv_json({"welcome", "error", "redirect"})
    if w1.get("type") != "welcome":
        print(f"redirect: node 1 should own a new room, got {w1}")
        return 1
    print(f"redirect: node 1 welcome id {w1['id']} room {room}")
    second = WebSocket(url2)
    second.send_json(hello(room, "second"))
    r = second.recv_json({"welcome", "error", "redirect"})
    print(f"redirect: node 2 answered {json.dumps(r)}")
    if r.get("type") != "redirect":
        return 1
    try:
        second.recv()
    except Closed as c:
        print(f"redirect: node 2 closed with {c.code}")
    except (ConnectionError, OSError):
        pass
    second.close()
    third = WebSocket(r["url"])
    third.send_json(hello(room, "second"))
    w3 = third.recv_json({"welcome", "error", "redirect"})
    peers = [p.get("name") for p in w3.get("peers", [])]
    print(f"redirect: after following {r['url']}: {w3.get('type')} with peers {peers}")
    if w3.get("type") != "welcome" or "first" not in peers:
        return 1
    j = first.recv_json({"peer_joined"})
    print(f"redirect: node 1's user saw peer_joined {j['peer']['name']}")
    return 0 if j["peer"]["name"] == "second" else 1


def main(argv):
    cmds = {"session": (session, 2, 2), "hold": (hold, 2, 3), "redirect": (redirect, 3, 3)}
    if len(argv) < 2 or argv[1] not in cmds or not cmds[argv[1]][1] <= len(argv) - 2 <= cmds[argv[1]][2]:
        print(__doc__)
        return 2
    fn = cmds[argv[1]][0]
    try:
        return fn(*argv[2:])
    except (OSError, ConnectionError, TimeoutError, Closed, ValueError, KeyError) as e:
        print(f"{argv[1]}: {type(e).__name__}: {e}")
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
