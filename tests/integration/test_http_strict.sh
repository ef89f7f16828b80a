#!/usr/bin/env bash
# test_http_strict.sh - what the HTTP layer itself refuses, sent as raw
# bytes: every answer is one application/problem+json document with a code,
# followed by closing the connection, and nothing after it is answered as a
# second request (request smuggling, RFC 9112 6.3): two Content-Length
# fields, Content-Length with Transfer-Encoding, a malformed request line,
# a bare LF, a NUL, whitespace before a colon, 414, 431, 505, an unknown
# transfer coding, HTTP/1.1 without Host, %00 in the target and in ?spec=
# (as a raw request, and on a kept-alive connection's second request, which
# the gate does not see). With TLS the gate cannot read heads: there the
# library's own checks apply (see the README's limitations).
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

# raw HEX_OR_TEXT: send the bytes (python escapes allowed) and read until
# the server closes (5 s at most); prints "STATUS|CONTENT-TYPE|CODE|RESPONSES|CLOSED"
raw() {
    python3 - "$PORT" "$1" <<'EOF'
import json, re, socket, sys, time
port, data = int(sys.argv[1]), sys.argv[2].encode("latin-1").decode("unicode_escape").encode("latin-1")
s = socket.create_connection(("127.0.0.1", port))
s.sendall(data)
s.settimeout(5)
buf, closed, t0 = b"", 0, time.time()
while time.time() - t0 < 5:
    try:
        d = s.recv(65536)
    except socket.timeout:
        break
    except OSError:
        closed = 1
        break
    if not d:
        closed = 1
        break
    buf += d
head, _, body = buf.partition(b"\r\n\r\n")
lines = head.decode("latin-1").split("\r\n")
status = lines[0].split(" ")[1] if lines and " " in lines[0] else "none"
ctype = next((l.split(":", 1)[1].strip() for l in lines[1:] if l.lower().startswith("content-type:")), "")
clen = next((int(l.split(":", 1)[1]) for l in lines[1:] if l.lower().startswith("content-length:")), 0)
try:
    code = json.loads(body[:clen]).get("code", "")
except Exception:
    code = "not-json"
print("%s|%s|%s|%d|%d" % (status, ctype, code, len(re.findall(rb"(?:^|\n)HTTP/1\.1 [0-9]{3} ", buf)), closed))
EOF
}

# refused DESCRIPTION REQUEST STATUS CODE
refused() {
    expect_eq "$1" "$(raw "$2")" "$3|application/problem+json|$4|1|1"
}

check_all() {
    local H='Host: x\r\n'
    refused "two Content-Length fields, the second request smuggled in the body" \
        'POST /v1/jobs HTTP/1.1\r\n'"$H"'Content-Type: model/obj\r\nContent-Length: 38\r\nContent-Length: 0\r\n\r\nGET /healthz HTTP/1.1\r\nHost: x\r\n\r\n' 400 bad_request
    refused "Content-Length with Transfer-Encoding" \
        'POST /v1/jobs HTTP/1.1\r\n'"$H"'Content-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n' 400 bad_request
    refused "a Content-Length that is not a number" 'POST /v1/jobs HTTP/1.1\r\n'"$H"'Content-Length: 5, 5\r\n\r\nhello' 400 bad_request
    refused "a malformed request line" 'GARBAGE\r\n\r\n' 400 bad_request
    refused "a request line with two spaces" 'GET  /healthz HTTP/1.1\r\n'"$H"'\r\n' 400 bad_request
    refused "a bare LF" 'GET /healthz HTTP/1.1\n'"$H"'\r\n' 400 bad_request
    refused "a NUL in a header" 'GET /healthz HTTP/1.1\r\nHost: x\x00y\r\n\r\n' 400 bad_request
    refused "whitespace before a colon" 'GET /healthz HTTP/1.1\r\n'"$H"'X-A : 1\r\n\r\n' 400 bad_request
    refused "an obsolete line folding" 'GET /healthz HTTP/1.1\r\n'"$H"'X-A: 1\r\n 2\r\n\r\n' 400 bad_request
    refused "HTTP/1.1 without Host" 'GET /healthz HTTP/1.1\r\n\r\n' 400 bad_request
    refused "two Host fields" 'GET /healthz HTTP/1.1\r\n'"$H$H"'\r\n' 400 bad_request
    refused "HTTP/2.0" 'GET /healthz HTTP/2.0\r\n'"$H"'\r\n' 505 http_version_not_supported
    refused "HTTP/1.2" 'GET /healthz HTTP/1.2\r\n'"$H"'\r\n' 505 http_version_not_supported
    refused "a transfer coding other than chunked" 'POST /v1/jobs HTTP/1.1\r\n'"$H"'Transfer-Encoding: gzip\r\n\r\n' 501 not_implemented
    refused "%00 in the path" 'GET /healthz%00x HTTP/1.1\r\n'"$H"'\r\n' 400 bad_request
    refused "%00 in ?spec=" 'POST /v1/jobs?spec=%7B%7D%00junk HTTP/1.1\r\n'"$H"'Content-Type: model/obj\r\nContent-Length: 1\r\n\r\nv' 400 bad_request
    refused "a target of 9000 bytes" "GET /$(head -c 9000 /dev/zero | tr '\0' a) HTTP/1.1\\r\\n${H}\\r\\n" 414 uri_too_long
    refused "a head of 20000 bytes" "GET /healthz HTTP/1.1\\r\\n${H}X-Big: $(head -c 20000 /dev/zero | tr '\0' a)\\r\\n\\r\\n" 431 header_too_large
    refused "an absolute-form target" 'GET http://x/healthz HTTP/1.1\r\n'"$H"'\r\n' 400 bad_request
    # the same on a kept-alive connection's second request (checked by the handler, not the gate)
    expect_eq "a good request, then two Content-Length fields on the same connection" \
        "$(raw 'GET /healthz HTTP/1.1\r\nHost: x\r\n\r\nPOST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: model/obj\r\nContent-Length: 1\r\nContent-Length: 40\r\n\r\nvGET /healthz HTTP/1.1\r\nHost: x\r\n\r\n' | cut -d'|' -f4,5)" "2|1"
    expect_eq "a good request, then one without Host on the same connection" \
        "$(raw 'GET /healthz HTTP/1.1\r\nHost: x\r\n\r\nGET /healthz HTTP/1.1\r\n\r\nGET /healthz HTTP/1.1\r\nHost: x\r\n\r\n' | cut -d'|' -f4,5)" "2|1"
    expect_eq "a good request, then %00 in ?spec= on the same connection" \
        "$(raw 'GET /healthz HTTP/1.1\r\nHost: x\r\n\r\nPOST /v1/jobs?spec=%7B%7D%00x HTTP/1.1\r\nHost: x\r\nContent-Type: model/obj\r\nContent-Length: 1\r\n\r\nv' | cut -d'|' -f4,5)" "2|1"
    # and a good request still works
    expect_eq "a plain GET /healthz" "$(raw 'GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n' | cut -d'|' -f1,4)" "200|1"
    expect_eq "HTTP/1.0 without Host" "$(raw 'GET /healthz HTTP/1.0\r\n\r\n' | cut -d'|' -f1,4)" "200|1"
}

start_daemon "$CM_T/data" --workers 1
check_all
grep -q '"refused_by":"gate"' "$DAEMON_LOG" || fail "the gate's refusals are not logged"
req GET /metrics
grep -q 'circlemap_http_requests_total{route="other",code="400"}' "$CM_T/body" || fail "the gate's refusals are not counted in /metrics"
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
