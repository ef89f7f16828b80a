#!/usr/bin/env bash
# test_concurrency.sh - 50 jobs from 8 concurrent clients (xargs -P 8):
# meshes of six sizes and three boundary kinds, raw and multipart uploads.
# Every client polls its own job and checks its own result: one vt line per
# vertex of the mesh it sent (so no result went to the wrong job) and no
# flipped face in its statistics. Prints the throughput.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

for r in 8 9 10 11 12 13; do sample "$CM_T/s$r.obj" "$r"; done
start_daemon "$CM_T/data" --queue-length 64

client() {
    local i="$1" r=$((8 + $1 % 6)) kind
    local mesh="$CM_T/s$r.obj" out="$CM_T/c$i"
    case $((i % 3)) in
        0) kind=natural ;;
        1) kind=disk ;;
        2) kind=rectangle ;;
    esac
    local spec="{\"boundary\":\"$kind\"}" code id state=""
    if ((i % 2)); then
        code=$(curl -sS -o "$out.post" -w '%{http_code}' -H 'Content-Type: model/obj' \
            --data-binary "@$mesh" --url-query "spec=$spec" "$BASE/v1/jobs")
    else
        code=$(curl -sS -o "$out.post" -w '%{http_code}' -F "mesh=@$mesh;type=model/obj" \
            -F "spec=$spec;type=application/json" "$BASE/v1/jobs")
    fi
    [[ "$code" == 202 ]] || { echo "FAIL $i: POST gave $code: $(cat "$out.post")"; return 0; }
    id=$(sed -n 's/^  "id": "\([0-9a-f]*\)",$/\1/p' "$out.post")
    local k
    for k in $(seq 1 3000); do
        curl -sS -o "$out.st" "$BASE/v1/jobs/$id" || true
        state=$(sed -n 's/^  "state": "\([a-z]*\)",$/\1/p' "$out.st")
        [[ "$state" == succeeded || "$state" == failed || "$state" == canceled ]] && break
        sleep 0.2
    done
    [[ "$state" == succeeded ]] || { echo "FAIL $i: job $id is $state"; return 0; }
    curl -sS -o "$out.obj" "$BASE/v1/jobs/$id/result"
    curl -sS -o "$out.stats" "$BASE/v1/jobs/$id/stats"
    local nv nvt
    nv=$(grep -c '^v ' "$mesh")
    nvt=$(grep -c '^vt ' "$out.obj")
    [[ "$nv" == "$nvt" ]] || { echo "FAIL $i: job $id result has $nvt vt lines for $nv vertices"; return 0; }
    grep -q '"flipped_faces": 0,' "$out.stats" || { echo "FAIL $i: job $id has flipped faces"; return 0; }
    echo "OK $i $id"
}
export -f client
export BASE CM_T

t0=$(date +%s.%N)
seq 0 49 | xargs -P 8 -n 1 bash -c 'client "$0"' >"$CM_T/clients.txt" 2>&1
t1=$(date +%s.%N)
if grep -v '^OK ' "$CM_T/clients.txt" | grep -q .; then
    grep -v '^OK ' "$CM_T/clients.txt" | head -n 20 >&2
    fail "some clients failed (above)"
fi
expect_eq "50 clients succeeded" "$(grep -c '^OK ' "$CM_T/clients.txt")" 50
expect_eq "50 distinct job ids" "$(awk '{print $3}' "$CM_T/clients.txt" | sort -u | wc -l)" 50
python3 -c "import sys; t=float(sys.argv[2])-float(sys.argv[1]); print('test_concurrency: 50 jobs (469-1015 vertices) in %.1f s, %.0f jobs per minute' % (t, 50*60/t))" "$t0" "$t1"

req GET /metrics
expect_eq "submitted counter" "$(metric circlemap_jobs_submitted_total)" 50
expect_eq "succeeded counter" "$(metric 'circlemap_jobs_finished_total{state="succeeded"}')" 50
expect_eq "nothing queued" "$(metric circlemap_queue_depth)" 0
req GET "/v1/jobs?limit=100"
expect_eq "the list holds all 50" "$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["jobs"]))' "$CM_T/body")" 50

stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
