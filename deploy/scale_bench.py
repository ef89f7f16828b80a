#!/usr/bin/env python3
"""scale_bench.py - circlemapd on Redis with 1, 2 and 3 daemons: jobs per
minute, the Redis store's overhead per job over the local directory, and
the status-poll latency through Redis under load (docs/scale-out.md has
the figures). A program, not a test: it prints a Markdown table.

usage: deploy/scale_bench.py BUILD_DIR [--jobs N] [--faces 10000,40000] [--daemons 1,2,3]

It starts its own redis-server (a free loopback port, a temporary
directory, appendonly yes, appendfsync always) and its own daemons
(--workers 1 each, so that N daemons are N workers), makes the meshes with
make_sample (a disk of about F triangles), submits N jobs from 4 clients
spread over the daemons and waits for all of them. Jobs per minute =
N / (time from the first POST to the last success). The overhead is the
mean time from POST to success of one job at a time, one daemon, Redis
minus the data directory, on the same mesh. The status polls are GET
/v1/jobs/{id} on a daemon other than the one running the job, timed while
the 3-daemon run is in progress (p50, p99 over all polls).
"""
import json, os, shutil, socket, statistics, subprocess, sys, tempfile, threading, time
import urllib.error, urllib.request

args = sys.argv[1:]
if not args:
    sys.exit(__doc__)
build = args[0]
opt = {"--jobs": "24", "--faces": "10000,40000", "--daemons": "1,2,3"}
for i in range(1, len(args) - 1, 2):
    opt[args[i]] = args[i + 1]
NJOBS = int(opt["--jobs"])
FACES = [int(x) for x in opt["--faces"].split(",")]
DAEMONS = [int(x) for x in opt["--daemons"].split(",")]
tmp = tempfile.mkdtemp(prefix="cm-scale-bench.")
procs = []


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def call(method, url, body=None, headers=None):
    req = urllib.request.Request(url, data=body, method=method, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=600) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def start_redis():
    port = free_port()
    d = os.path.join(tmp, "redis-%d" % port)
    os.makedirs(d)
    p = subprocess.Popen(["redis-server", "--port", str(port), "--bind", "127.0.0.1", "--dir", d, "--appendonly", "yes",
                          "--appendfsync", "always", "--save", "", "--logfile", os.path.join(d, "log")])
    procs.append(p)
    for _ in range(100):
        if subprocess.run(["redis-cli", "-p", str(port), "ping"], capture_output=True, text=True).stdout.strip() == "PONG":
            return p, port
        time.sleep(0.05)
    sys.exit("redis-server did not start")


def start_daemon(store_args, n):
    log = os.path.join(tmp, "daemon-%d-%d.log" % (n, time.time_ns()))
    f = open(log, "w")
    p = subprocess.Popen([os.path.join(build, "circlemapd"), "--listen", "127.0.0.1:0", "--workers", "1",
                          "--queue-length", "1000", "--data-dir", os.path.join(tmp, "data-%d-%d" % (n, time.time_ns()))]
                         + store_args, stderr=f)
    procs.append(p)
    for _ in range(300):
        for line in open(log):
            if '"event":"listening"' in line:
                return p, "http://127.0.0.1:%d" % json.loads(line)["port"]
        time.sleep(0.1)
    sys.exit("circlemapd did not start: " + open(log).read()[-500:])


def stop(ps):
    for p in ps:
        p.terminate()
    for p in ps:
        p.wait()


def mesh(faces):
    rings = max(4, int((faces / 6) ** 0.5 + 0.5))  # make_sample's disk: about 6 r^2 triangles
    path = os.path.join(tmp, "disk-%d.obj" % faces)
    subprocess.run([os.path.join(build, "make_sample"), path, "--rings", str(rings)], check=True, capture_output=True)
    tris = sum(1 for line in open(path) if line.startswith("f "))
    return open(path, "rb").read(), tris


def wait_done(base, jid):
    while True:
        st, body = call("GET", base + "/v1/jobs/" + jid)
        if st == 200 and json.loads(body)["state"] in ("succeeded", "failed", "canceled"):
            return json.loads(body)["state"]
        time.sleep(0.05)


def run_batch(bases, data, n, polls=None):
    """n jobs from 4 clients over the daemons; seconds from the first POST to the last success."""
    ids, lock, bad = [], threading.Lock(), []

    def client(k):
        for i in range(k, n, 4):
            base = bases[i % len(bases)]
            st, body = call("POST", base + "/v1/jobs", data, {"Content-Type": "model/obj"})
            if st != 202:
                bad.append("POST %d" % st)
                continue
            jid = json.loads(body)["id"]
            with lock:
                ids.append(jid)
            other = bases[(i + 1) % len(bases)]
            if wait_done(other, jid) != "succeeded":
                bad.append(jid)

    stop_polls = threading.Event()

    def poller():
        while not stop_polls.is_set():
            with lock:
                jid = ids[-1] if ids else None
            if jid:
                t = time.perf_counter()
                call("GET", bases[-1] + "/v1/jobs/" + jid)
                polls.append(time.perf_counter() - t)
            time.sleep(0.01)

    t0 = time.perf_counter()
    ts = [threading.Thread(target=client, args=(k,)) for k in range(4)]
    pt = threading.Thread(target=poller) if polls is not None else None
    for t in ts:
        t.start()
    if pt:
        pt.start()
    for t in ts:
        t.join()
    el = time.perf_counter() - t0
    stop_polls.set()
    if pt:
        pt.join()
    if bad:
        sys.exit("failed jobs: %s" % bad[:5])
    return el


def one_at_a_time(base, data, n):
    times = []
    for _ in range(n):
        t = time.perf_counter()
        st, body = call("POST", base + "/v1/jobs", data, {"Content-Type": "model/obj"})
        assert st == 202, body
        assert wait_done(base, json.loads(body)["id"]) == "succeeded"
        times.append(time.perf_counter() - t)
    return statistics.mean(times)


try:
    rows, polls_all = [], []
    print("| mesh (triangles) | daemons | jobs | seconds | jobs/min |")
    print("|---|---|---|---|---|")
    for faces in FACES:
        data, tris = mesh(faces)
        for nd in DAEMONS:
            redis, port = start_redis()
            ds = [start_daemon(["--store", "redis://127.0.0.1:%d/0" % port], k) for k in range(nd)]
            bases = [b for _, b in ds]
            run_batch(bases, data, 2)  # warm-up (page cache, first connections)
            polls = [] if nd == max(DAEMONS) else None
            el = run_batch(bases, data, NJOBS, polls)
            if polls is not None:
                polls_all.append((tris, polls))
            print("| %d | %d | %d | %.1f | %.1f |" % (tris, nd, NJOBS, el, NJOBS / el * 60), flush=True)
            stop([p for p, _ in ds])
            stop([redis])
    print()
    print("| mesh (triangles) | one job at a time, local directory (s) | the same on Redis (s) | Redis overhead per job (ms) |")
    print("|---|---|---|---|")
    for faces in FACES:
        data, tris = mesh(faces)
        p, base = start_daemon([], 9)
        one_at_a_time(base, data, 2)
        local = one_at_a_time(base, data, 8)
        stop([p])
        redis, port = start_redis()
        p, base = start_daemon(["--store", "redis://127.0.0.1:%d/0" % port], 9)
        one_at_a_time(base, data, 2)
        red = one_at_a_time(base, data, 8)
        stop([p, redis])
        print("| %d | %.3f | %.3f | %.0f |" % (tris, local, red, (red - local) * 1000), flush=True)
    print()
    print("| mesh (triangles) | status polls | p50 (ms) | p99 (ms) |")
    print("|---|---|---|---|")
    for tris, polls in polls_all:
        q = sorted(polls)
        print("| %d | %d | %.2f | %.2f |" % (tris, len(q), q[len(q) // 2] * 1000, q[min(len(q) - 1, int(len(q) * 0.99))] * 1000))
finally:
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait()
    shutil.rmtree(tmp, ignore_errors=True)
