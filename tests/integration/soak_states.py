#!/usr/bin/env python3
"""soak_states.py PORT SOAK_JSON - poll every job test_soak.sh saw answered
202 until it ends (300 s in all at most); print "SUCCEEDED OTHER FIRST_OTHER"."""
import http.client
import json
import sys
import time

port, ids = int(sys.argv[1]), json.load(open(sys.argv[2]))["accepted"]
deadline, ok, other = time.time() + 300, 0, []
c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
for job in ids:
    while True:
        c.request("GET", "/v1/jobs/" + job)
        r = c.getresponse()
        st = json.loads(r.read()).get("state") if r.status == 200 else "http-%d" % r.status
        if st not in ("queued", "running") or time.time() > deadline:
            break
        time.sleep(0.2)
    if st == "succeeded":
        ok += 1
    else:
        other.append("%s:%s" % (job, st))
print(ok, len(other), other[0] if other else "-")
