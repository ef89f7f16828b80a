-- poll.lua - wrk script for bench/service_bench.sh: status polls of one job.
--
-- wrk requests the URL it is given (GET /v1/jobs/{id}, the status document
-- a client polls while its job runs); this script only adds the request
-- headers a poller sends and, at the end, prints one machine-readable line
-- so that the benchmark does not have to parse wrk's human report:
--
--   POLL_RESULT requests=N duration_us=D rps=R p50_us=A p90_us=B p99_us=C
--               max_us=M errors=E non2xx=S
--
-- Latencies are wrk's (per request, connect excluded); errors counts connect,
-- read, write and timeout errors, non2xx the answers outside 2xx/3xx (wrk's
-- summary.errors.status). Plain GETs without If-None-Match, so every answer
-- is a full 200 with the document: the worst case for the server (a poller
-- that sends the ETag gets a 304 without a body).

wrk.method = "GET"
wrk.headers["Accept"] = "application/json"

function done(summary, latency, requests)
    local e = summary.errors
    local secs = summary.duration / 1e6
    io.write(string.format(
        "POLL_RESULT requests=%d duration_us=%d rps=%.1f p50_us=%d p90_us=%d p99_us=%d max_us=%d errors=%d non2xx=%d\n",
        summary.requests, summary.duration, summary.requests / secs,
        latency:percentile(50), latency:percentile(90), latency:percentile(99), latency.max,
        e.connect + e.read + e.write + e.timeout, e.status))
end
