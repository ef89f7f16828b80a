#!/usr/bin/env bash
# test_tls.sh - HTTPS with --tls-cert/--tls-key: a self-signed certificate
# made with openssl for 127.0.0.1; a job submitted and fetched over TLS;
# plain HTTP on the TLS port gets no answer.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
command -v openssl >/dev/null || fail "openssl is needed to make the test certificate"

openssl req -x509 -newkey rsa:2048 -nodes -keyout "$CM_T/key.pem" -out "$CM_T/cert.pem" -days 2 \
    -subj "/CN=127.0.0.1" -addext "subjectAltName=IP:127.0.0.1" >/dev/null 2>&1 || fail "openssl could not make a certificate"
sample "$CM_T/s12.obj" 12
start_daemon "$CM_T/data" --tls-cert "$CM_T/cert.pem" --tls-key "$CM_T/key.pem"
check "the start-up line says TLS" grep -q '"tls":true' "$DAEMON_LOG"
PLAIN="$BASE"
BASE="https://127.0.0.1:$PORT"
CURL_EXTRA=(--cacert "$CM_T/cert.pem")
req GET /healthz
expect_eq "healthz over TLS" "$CODE" 200
submit_obj "$CM_T/s12.obj"
expect_eq "POST over TLS" "$CODE" 202
expect_eq "job over TLS" "$(wait_final "$JOB")" succeeded
req GET "/v1/jobs/$JOB/result"
expect_eq "result over TLS" "$(vt_count "$CM_T/body")" "$(vertex_count "$CM_T/s12.obj")"
code=$(curl -sS -m 5 -o /dev/null -w '%{http_code}' "$PLAIN/healthz" 2>/dev/null)
[[ "$code" != 200 ]] || fail "plain HTTP was answered on the TLS port"
CURL_EXTRA=()
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0

# a certificate file that does not exist stops the start-up
"$CM_DAEMON" --listen 127.0.0.1:0 --data-dir "$CM_T/data" --tls-cert "$CM_T/none.pem" --tls-key "$CM_T/key.pem" 2>"$CM_T/err"
expect_eq "missing certificate" "$?" 1
finish
