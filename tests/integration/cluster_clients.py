#!/usr/bin/env python3
"""cluster_clients.py - the clients of test_redis_cluster.sh: N threads,
each submitting jobs to a random daemon of the cluster, polling each from
another daemon until it is final, and fetching its result and statistics
from a third; every result is checked (one vt per vertex of the input,
statistics present, no flipped face).

usage: cluster_clients.py MESH.obj JOBS CLIENTS TOKEN BASE1 BASE2 BASE3 ...
Prints one line per job: "<id> <submitted-to> <polled-from> <fetched-from>",
then "ok <n>" or the problems, one per line, "FAIL ..." (exit 1).
"""
import json
import random
import sys
import threading
import time
import urllib.error
import urllib.request

mesh_path, jobs, clients, token = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
bases = sys.argv[5:]
mesh = open(mesh_path, "rb").read()
nv = sum(1 for line in mesh.decode().splitlines() if line.startswith("v "))
lock = threading.Lock()
lines, problems = [], []


def call(method, url, body=None, headers=None):
    h = {"Authorization": "Bearer " + token}
    h.update(headers or {})
    req = urllib.request.Request(url, data=body, method=method, headers=h)
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.read(), r.headers
    except urllib.error.HTTPError as e:
        return e.code, e.read(), e.headers


def one(rng):
    a, b, c = rng.sample(range(len(bases)), 3) if len(bases) >= 3 else (0, 0, 0)
    st, body, _ = call("POST", bases[a] + "/v1/jobs", mesh, {"Content-Type": "model/obj"})
    if st != 202:
        return "POST to %s: %d %s" % (bases[a], st, body[:200])
    jid = json.loads(body)["id"]
    deadline = time.time() + 240
    state = None
    while time.time() < deadline:
        st, body, _ = call("GET", bases[b] + "/v1/jobs/" + jid)
        if st != 200:
            return "job %s: GET on %s: %d %s" % (jid, bases[b], st, body[:200])
        state = json.loads(body)["state"]
        if state in ("succeeded", "failed", "canceled"):
            break
        time.sleep(0.1)
    if state != "succeeded":
        return "job %s ended %s (polled on %s)" % (jid, state, bases[b])
    st, body, _ = call("GET", bases[c] + "/v1/jobs/" + jid + "/result")
    if st != 200:
        return "job %s: result on %s: %d" % (jid, bases[c], st)
    nvt = sum(1 for line in body.decode().splitlines() if line.startswith("vt "))
    if nvt != nv:
        return "job %s: %d vt for %d vertices" % (jid, nvt, nv)
    st, body, _ = call("GET", bases[c] + "/v1/jobs/" + jid + "/stats")
    if st != 200:
        return "job %s: stats on %s: %d" % (jid, bases[c], st)
    stats = json.loads(body)
    if stats.get("quality", {}).get("flipped_faces") != 0:
        return "job %s: stats without quality.flipped_faces 0" % jid
    with lock:
        lines.append("%s %d %d %d" % (jid, a, b, c))
    return None


def client(k, n):
    rng = random.Random(1000 + k)
    for _ in range(n):
        try:
            p = one(rng)
        except Exception as e:  # a connection refused, a timeout: a problem like the others
            p = "client %d: %r" % (k, e)
        if p:
            with lock:
                problems.append(p)


threads = []
for k in range(clients):
    n = jobs // clients + (1 if k < jobs % clients else 0)
    t = threading.Thread(target=client, args=(k, n))
    t.start()
    threads.append(t)
for t in threads:
    t.join()
for line in lines:
    print(line)
for p in problems:
    print("FAIL " + p)
print("ok %d" % len(lines))
sys.exit(1 if problems else 0)
