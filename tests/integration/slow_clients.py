#!/usr/bin/env python3
"""slow_clients.py - hostile and slow HTTP clients for the daemon's tests.

  slow_clients.py loris PORT N HOLD_S       N connections from 127.0.0.2 and
      up (25 per address), each sending one header line a second and never
      ending its head, held for HOLD_S seconds. Prints one JSON line when all
      are open ("open": N), then, at the end, how many the server closed and
      how many got an answer (and its status line).
  slow_clients.py drip PORT INTERVAL_S       one request whose header lines come
      every INTERVAL_S; prints the seconds until the server answered or closed,
      and the status line.
  slow_clients.py trickle PORT RATE TOTAL     one POST announcing TOTAL bytes and
      sending RATE bytes/s; prints the seconds until the server cut it off and
      how many bytes went out.
  slow_clients.py keepalive_drip PORT INTERVAL_S   one good request, then on
      the same connection a second head one byte every INTERVAL_S; prints the
      seconds until the server closed.
  slow_clients.py stall PORT N SIZE_MB        N POSTs each announcing SIZE_MB
      MiB and sending all but one byte of it, then waiting; prints "stalled"
      when all are sent, then holds them until stdin closes.

Only the standard library; loopback only.
"""
import json
import socket
import sys
import time


def connect(port, src=None):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if src:
        s.bind((src, 0))
    s.connect(("127.0.0.1", port))
    return s


def loris(port, n, hold):
    socks = []
    for i in range(n):
        src = "127.0.0.%d" % (2 + i // 25)
        s = connect(port, src)
        s.setblocking(False)
        try:
            s.send(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
        except OSError:
            pass
        socks.append(s)
    print(json.dumps({"open": len(socks)}), flush=True)
    closed = answered = 0
    statuses = {}
    alive = set(range(len(socks)))
    t_end = time.time() + hold
    k = 0
    while time.time() < t_end and alive:
        for i in list(alive):
            s = socks[i]
            try:
                data = s.recv(4096)
                if data == b"":
                    closed += 1
                    alive.discard(i)
                    continue
                answered += 1
                line = data.split(b"\r\n", 1)[0].decode("latin-1")
                statuses[line] = statuses.get(line, 0) + 1
                alive.discard(i)
                continue
            except BlockingIOError:
                pass
            except OSError:
                closed += 1
                alive.discard(i)
                continue
            try:
                s.send(b"X-Slow-%d: %d\r\n" % (k, k))
            except OSError:
                pass
        k += 1
        time.sleep(1.0)
    print(json.dumps({"open_at_end": len(alive), "closed": closed, "answered": answered, "statuses": statuses}),
          flush=True)
    for s in socks:
        s.close()


def read_answer(s, t0):
    s.settimeout(0.05)
    try:
        data = s.recv(4096)
    except socket.timeout:
        return None
    except OSError:
        return (time.time() - t0, "closed")
    if data == b"":
        return (time.time() - t0, "closed")
    return (time.time() - t0, data.split(b"\r\n", 1)[0].decode("latin-1"))


def send_slowly(s, pieces, interval, t0, limit=None):
    """Send pieces one every interval seconds until the server answers or
    closes: (seconds since t0, status line or "closed"), or None."""
    for piece in pieces:
        try:
            s.send(piece)
        except OSError:
            return None
        t_next = time.time() + interval
        while time.time() < t_next:
            r = read_answer(s, t0)
            if r:
                return r
        if limit and time.time() - t0 > limit:
            return None
    return None


def drip(port, interval):
    s = connect(port)
    t0 = time.time()
    lines = [b"GET /healthz HTTP/1.1\r\n", b"Host: x\r\n"] + [b"X-Drip-%d: 1\r\n" % i for i in range(1000)]
    r = send_slowly(s, lines, interval, t0)
    if r:
        print(json.dumps({"seconds": round(r[0], 2), "answer": r[1]}))
        return
    print(json.dumps({"seconds": round(time.time() - t0, 2), "answer": "none"}))


def trickle(port, rate, total):
    s = connect(port)
    t0 = time.time()
    s.send(b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: model/obj\r\nContent-Length: %d\r\n\r\n" % total)
    sent = 0
    while sent < total and time.time() - t0 < 120:
        try:
            s.send(b"#" * rate)
            sent += rate
        except OSError:
            break
        t_next = time.time() + 1.0
        while time.time() < t_next:
            r = read_answer(s, t0)
            if r:
                print(json.dumps({"seconds": round(r[0], 2), "answer": r[1], "sent": sent}))
                return
    print(json.dumps({"seconds": round(time.time() - t0, 2), "answer": "none", "sent": sent}))


def keepalive_drip(port, interval):
    s = connect(port)
    s.send(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
    s.settimeout(5)
    first = s.recv(4096).split(b"\r\n", 1)[0].decode("latin-1")
    t0 = time.time()
    head = b"GET /healthz HTTP/1.1\r\nHost: x\r\n" + b"X-Drip: " + b"a" * 4000
    r = send_slowly(s, [bytes([b]) for b in head], interval, t0, limit=120)
    if r:
        print(json.dumps({"first": first, "seconds": round(r[0], 2), "answer": r[1]}))
        return
    print(json.dumps({"first": first, "seconds": round(time.time() - t0, 2), "answer": "none"}))


def stall(port, n, size_mb):
    total = size_mb << 20
    chunk = b"v 0 0 0\n" * 8192
    socks = []
    for i in range(n):
        s = connect(port, "127.0.0.%d" % (2 + i))
        s.send(b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: model/obj\r\nContent-Length: %d\r\n\r\n" % total)
        left = total - 1
        while left > 0:
            k = min(left, len(chunk))
            s.sendall(chunk[:k])
            left -= k
        socks.append(s)
    print("stalled", flush=True)
    sys.stdin.read()
    for s in socks:
        s.close()


def main():
    cmd, port = sys.argv[1], int(sys.argv[2])
    if cmd == "loris":
        loris(port, int(sys.argv[3]), float(sys.argv[4]))
    elif cmd == "drip":
        drip(port, float(sys.argv[3]))
    elif cmd == "trickle":
        trickle(port, int(sys.argv[3]), int(sys.argv[4]))
    elif cmd == "keepalive_drip":
        keepalive_drip(port, float(sys.argv[3]))
    elif cmd == "stall":
        stall(port, int(sys.argv[3]), int(sys.argv[4]))
    else:
        sys.exit("unknown command " + cmd)


if __name__ == "__main__":
    main()
