#!/usr/bin/env python3
"""soak_clients.py - mixed load for test_soak.sh: good, bad and slow clients.

  soak_clients.py PORT SECONDS MESH_DIR OUT_JSON

For SECONDS, on 127.0.0.1:PORT (the daemon may be killed and restarted on
the same port meanwhile; every client retries through refused connections):
  - 3 good clients submit meshes from MESH_DIR (*.obj), poll their status and
    fetch the result of those that succeed; every job answered 202 is
    recorded with its id;
  - 2 bad clients send malformed requests (garbage heads, two Content-Length
    fields, a bad spec, an oversized Content-Length, a closed mesh with
    "charts": "single", %00 in ?spec=) and check each answer is a problem
    document (or a refused connection during a restart);
  - 1 slow client keeps 30 connections that send a header line now and then.
At the end OUT_JSON gets {"accepted": [ids], "good": n, "bad": n, "bad_ok": n,
"unexpected": [first few]} and the process exits 0.
Only the standard library.
"""
import glob
import http.client
import json
import os
import random
import socket
import sys
import threading
import time

PORT = int(sys.argv[1])
END = time.time() + float(sys.argv[2])
MESHES = sorted(glob.glob(os.path.join(sys.argv[3], "*.obj")))
OUT = sys.argv[4]
lock = threading.Lock()
state = {"accepted": [], "good": 0, "bad": 0, "bad_ok": 0, "unexpected": [], "results": 0}


def note_unexpected(what):
    with lock:
        if len(state["unexpected"]) < 20:
            state["unexpected"].append(what)


def request(method, path, body=None, headers=None, timeout=30):
    c = http.client.HTTPConnection("127.0.0.1", PORT, timeout=timeout)
    try:
        c.request(method, path, body=body, headers=headers or {})
        r = c.getresponse()
        data = r.read()
        return r.status, dict((k.lower(), v) for k, v in r.getheaders()), data
    finally:
        c.close()


def good(seed):
    rnd = random.Random(seed)
    while time.time() < END:
        mesh = rnd.choice(MESHES)
        spec = rnd.choice(['{"boundary":"natural"}', '{"boundary":"disk"}', '{"boundary":"rectangle"}'])
        with open(mesh, "rb") as f:
            body = f.read()
        try:
            st, h, data = request("POST", "/v1/jobs?spec=" + spec.replace('"', "%22").replace("{", "%7B")
                                  .replace("}", "%7D").replace(":", "%3A"), body, {"Content-Type": "model/obj"})
        except (OSError, http.client.HTTPException):
            time.sleep(0.2)
            continue
        if st == 202:
            job = json.loads(data)["id"]
            with lock:
                state["accepted"].append(job)
                state["good"] += 1
            t_poll = time.time() + 60
            while time.time() < min(END, t_poll):
                try:
                    st, h, data = request("GET", "/v1/jobs/" + job)
                except (OSError, http.client.HTTPException):
                    time.sleep(0.3)
                    continue
                if st == 200 and json.loads(data).get("state") == "succeeded":
                    try:
                        st, h, data = request("GET", "/v1/jobs/%s/result" % job)
                        if st == 200 and b"vt " in data:
                            with lock:
                                state["results"] += 1
                    except (OSError, http.client.HTTPException):
                        pass
                    break
                time.sleep(0.2)
        elif st not in (429, 503):
            note_unexpected("good submit %d %s" % (st, data[:200]))
            time.sleep(0.5)
        else:
            time.sleep(float(h.get("retry-after", "1")))


def raw(data):
    s = socket.create_connection(("127.0.0.1", PORT), timeout=10)
    try:
        s.sendall(data)
        buf = b""
        while True:
            d = s.recv(65536)
            if not d:
                break
            buf += d
        return buf
    finally:
        s.close()


BAD_RAW = [
    b"GARBAGE\r\n\r\n",
    b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\nContent-Length: 0\r\n\r\nhello",
    b"GET /healthz HTTP/3.0\r\nHost: x\r\n\r\n",
    b"POST /v1/jobs?spec=%7B%7D%00 HTTP/1.1\r\nHost: x\r\nContent-Type: model/obj\r\nContent-Length: 1\r\n\r\nv",
    b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: model/obj\r\nContent-Length: 99999999999\r\nConnection: close\r\n\r\n",
]
CLOSED = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n"


def bad(seed):
    rnd = random.Random(seed)
    while time.time() < END:
        kind = rnd.randrange(3)
        try:
            if kind == 0:
                req = rnd.choice(BAD_RAW)
                buf = raw(req)
                if not buf:
                    # the connection ended without an answer: a kill -9 of the
                    # daemon does that; the same request again must be answered
                    with lock:
                        state["lost_to_restart"] = state.get("lost_to_restart", 0) + 1
                    time.sleep(1.5)
                    buf = raw(req)
                ok = buf.startswith(b"HTTP/1.1 4") or buf.startswith(b"HTTP/1.1 5")
                ok = ok and b"application/problem+json" in buf.split(b"\r\n\r\n")[0]
                if not ok:
                    note_unexpected("bad raw %d answered %r" % (BAD_RAW.index(req), buf[:120]))
            elif kind == 1:
                st, h, data = request("POST", "/v1/jobs?spec=%7B%22boundary%22%3A%22nope%22%7D", b"v 0 0 0\n",
                                      {"Content-Type": "model/obj"})
                ok = st == 400 and h.get("content-type") == "application/problem+json"
            else:
                # a closed mesh is refused by the one-disk pipeline only
                # (the default, "charts": "auto", maps it as an atlas)
                st, h, data = request("POST", "/v1/jobs?spec=%7B%22charts%22%3A%22single%22%7D", CLOSED,
                                      {"Content-Type": "model/obj"})
                ok = st in (422, 429, 503) and h.get("content-type") == "application/problem+json"
            with lock:
                state["bad"] += 1
                state["bad_ok"] += 1 if ok else 0
            if not ok and kind:
                note_unexpected("bad kind %d: %d" % (kind, st))
        except (OSError, http.client.HTTPException):
            time.sleep(0.2)
        time.sleep(0.05)


def slow():
    socks = []
    while time.time() < END:
        while len(socks) < 30:
            try:
                # from 127.0.0.2: the per-address limit is not the subject here
                s = socket.create_connection(("127.0.0.1", PORT), timeout=2, source_address=("127.0.0.2", 0))
                s.setblocking(False)
                s.send(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
                socks.append(s)
            except OSError:
                time.sleep(0.5)
                break
        for s in list(socks):
            try:
                s.send(b"X-Slow: 1\r\n")
                d = s.recv(4096)
                if d == b"" or d:
                    s.close()
                    socks.remove(s)
            except BlockingIOError:
                pass
            except OSError:
                s.close()
                socks.remove(s)
        time.sleep(1)
    for s in socks:
        s.close()


threads = [threading.Thread(target=good, args=(i,)) for i in range(3)]
threads += [threading.Thread(target=bad, args=(100 + i,)) for i in range(2)]
threads += [threading.Thread(target=slow)]
for t in threads:
    t.start()
for t in threads:
    t.join()
with open(OUT, "w") as f:
    json.dump(state, f)
