#!/usr/bin/env bash
# test_connections.sh - connection limits: with --per-ip-connections 1 a
# second connection from 127.0.0.1 is refused while the first is open;
# --connection-timeout 1 closes an idle connection after about a second,
# after which a new one is accepted; keep-alive serves several requests
# on one connection.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
start_daemon "$CM_T/data" --per-ip-connections 1 --connection-timeout 1

exec 3<>"/dev/tcp/127.0.0.1/$PORT" || fail "cannot open a TCP connection to the daemon"
code=$(curl -sS -m 5 -o /dev/null -w '%{http_code}' "$BASE/healthz" 2>/dev/null)
expect_eq "a second connection while one is open (per-IP limit 1)" "$code" 000
# the idle connection is closed by the server after --connection-timeout
t0=$(date +%s%N)
if read -r -t 10 line <&3; then fail "the server sent something on an idle connection: $line"; fi
t1=$(date +%s%N)
exec 3<&-
ms=$(( (t1 - t0) / 1000000 ))
note "idle connection closed after $ms ms"
(( ms < 8000 )) || fail "the idle connection was not closed by --connection-timeout 1 ($ms ms)"
sleep 0.2
req GET /healthz
expect_eq "a new connection after the idle one was closed" "$CODE" 200
# keep-alive: three requests, one connection
curl -sS -v -o /dev/null "$BASE/healthz" -o /dev/null "$BASE/v1/info" -o /dev/null "$BASE/readyz" 2>"$CM_T/v.txt"
expect_eq "three requests reuse one connection" "$(grep -c 'Re-using existing connection' "$CM_T/v.txt")" 2
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
