#!/usr/bin/env bash
# test_deploy_scaled.sh - the scaled deployment files (deploy/k8s-scaled/,
# deploy/compose.yaml) agree with the daemon, checked without a cluster or
# a container engine:
#   * static: the YAML parses; the overlay lists files that exist and the
#     base; the Deployment patch makes 3 replicas with RollingUpdate, puts
#     the store in Redis (CIRCLEMAPD_STORE redis://, the password from a
#     file of a Secret, never a literal) and /data on an emptyDir, the base's
#     PVC is deleted; the PodDisruptionBudget selects the daemon's pods; the
#     Redis StatefulSet runs with appendonly yes, appendfsync always,
#     noeviction and a volumeClaimTemplate mounted at its --dir; compose has
#     Redis and three daemons on the same store URL; every CIRCLEMAPD_*
#     variable is one `circlemapd --help` names;
#   * kubectl kustomize renders the overlay (when kubectl exists);
#   * live: Redis started as the files say (appendfsync always, noeviction,
#     a password) and three daemons with the compose file's environment
#     (the host made 127.0.0.1 and the port the test's): all ready, a job
#     posted to one is answered by the other two.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
SRC="${CM_SOURCE_DIR:?CM_SOURCE_DIR is set by ctest}"
PY=""
for p in python3 /usr/bin/python3; do
    if "$p" -c 'import yaml' 2>/dev/null; then PY="$p"; break; fi
done
[[ -n "$PY" ]] || fail "PyYAML is needed (python3-yaml; scripts/install-deps.sh installs it)"
"$CM_DAEMON" --help >"$CM_T/help.txt" 2>&1 || fail "circlemapd --help failed"

"$PY" - "$SRC" "$CM_T/help.txt" "$CM_T/env.sh" <<'EOF' || fail "static checks of the scaled deployment files (above)"
import os, re, sys, yaml
src, help_path, env_out = sys.argv[1:4]
ENVS = set(re.findall(r"env (CIRCLEMAPD_[A-Z0-9_]+)", open(help_path).read()))
bad = []
def ok(c, what):
    print(("ok   " if c else "FAIL ") + what)
    if not c:
        bad.append(what)
k = os.path.join(src, "deploy/k8s-scaled")
docs = {}
for fn in sorted(os.listdir(k)):
    if fn.endswith(".yaml"):
        docs[fn] = [d for d in yaml.safe_load_all(open(os.path.join(k, fn))) if d is not None]
kust = docs["kustomization.yaml"][0]
res = kust.get("resources", [])
ok("../k8s" in res, "the overlay is on the base (resources has ../k8s)")
for r in res:
    if r != "../k8s":
        ok(os.path.exists(os.path.join(k, r)), "resource %s exists" % r)
paths = [p["path"] for p in kust.get("patches", []) if "path" in p]
for p in paths:
    ok(os.path.exists(os.path.join(k, p)), "patch %s exists" % p)
inline = [p for p in kust.get("patches", []) if "patch" in p]
ok(any("$patch: delete" in p["patch"] and "PersistentVolumeClaim" in p["patch"] for p in inline), "the base's PVC is deleted")
dep = docs["deployment-patch.yaml"][0]
ok(dep["kind"] == "Deployment" and dep["spec"]["replicas"] == 3, "3 replicas")
ok(dep["spec"]["strategy"]["type"] == "RollingUpdate", "RollingUpdate")
c = dep["spec"]["template"]["spec"]["containers"][0]
env = {e["name"]: e.get("value") for e in c.get("env", [])}
for name in env:
    ok(name in ENVS, "%s is a variable circlemapd --help names" % name)
ok((env.get("CIRCLEMAPD_STORE") or "").startswith("redis://"), "the store is Redis: %s" % env.get("CIRCLEMAPD_STORE"))
ok("CIRCLEMAPD_REDIS_PASSWORD_FILE" in env and not any("PASSWORD" in n and n != "CIRCLEMAPD_REDIS_PASSWORD_FILE" for n in env),
   "the password from a file, no password variable")
vols = {v["name"]: v for v in dep["spec"]["template"]["spec"]["volumes"]}
ok("emptyDir" in vols.get("data", {}) and "persistentVolumeClaim" in vols["data"] and vols["data"]["persistentVolumeClaim"] is None,
   "/data is an emptyDir (the PVC's member deleted)")
ok("secret" in vols.get("redis-auth", {}), "the password is a Secret's file")
mounts = {m["name"]: m["mountPath"] for m in c.get("volumeMounts", [])}
ok(os.path.dirname(env.get("CIRCLEMAPD_REDIS_PASSWORD_FILE", "")) == mounts.get("redis-auth"), "the password file is in the Secret's mount")
pdb = docs["pdb.yaml"][0]
ok(pdb["kind"] == "PodDisruptionBudget" and pdb["spec"]["selector"]["matchLabels"] == {"app.kubernetes.io/name": "circlemapd"},
   "the PDB selects the daemon's pods")
ok(0 < pdb["spec"].get("minAvailable", 0) < 3, "the PDB keeps some of the 3 replicas")
by = {d["kind"]: d for d in docs["redis.yaml"]}
sts = by.get("StatefulSet")
ok(sts is not None and by.get("Service", {}).get("metadata", {}).get("name") == env.get("CIRCLEMAPD_STORE", "").split("//")[1].split(":")[0],
   "a Redis StatefulSet behind the Service the store URL names")
rc = sts["spec"]["template"]["spec"]["containers"][0]
cmd = " ".join(rc.get("command", []) + rc.get("args", []))
for flag in ("--appendonly yes", "--appendfsync always", "--maxmemory-policy noeviction", "--requirepass"):
    ok(flag in cmd, "redis-server %s" % flag)
m = re.search(r"--dir (\S+)", cmd)
vct = [t["metadata"]["name"] for t in sts["spec"].get("volumeClaimTemplates", [])]
rmounts = {v["name"]: v["mountPath"] for v in rc.get("volumeMounts", [])}
ok(m and vct and rmounts.get(vct[0]) == m.group(1), "the AOF directory is the volumeClaimTemplate's mount")
comp = yaml.safe_load(open(os.path.join(src, "deploy/compose.yaml")))
svcs = comp["services"]
daemons = [n for n in svcs if n.startswith("circlemapd")]
ok("redis" in svcs and len(daemons) == 3, "compose: Redis and three daemons")
stores = {svcs[n]["environment"]["CIRCLEMAPD_STORE"] for n in daemons}
ok(len(stores) == 1 and next(iter(stores)).startswith("redis://redis:"), "compose: one store URL for all three")
for n in daemons:
    for name in svcs[n]["environment"]:
        ok(name in ENVS, "compose %s: %s is a variable circlemapd --help names" % (n, name))
rcmd = " ".join(svcs["redis"]["command"])
for flag in ("--appendonly yes", "--appendfsync always", "--maxmemory-policy noeviction", "--requirepass"):
    ok(flag in rcmd, "compose redis-server %s" % flag)
with open(env_out, "w") as f:
    for name, value in svcs[daemons[0]]["environment"].items():
        if name not in ("CIRCLEMAPD_STORE", "CIRCLEMAPD_REDIS_PASSWORD_FILE"):
            f.write("export %s=%s\n" % (name, value))
sys.exit(1 if bad else 0)
EOF
CM_CHECKS=$((CM_CHECKS + 1))

if command -v kubectl >/dev/null; then
    kubectl kustomize "$SRC/deploy/k8s-scaled" >"$CM_T/rendered.yaml" 2>"$CM_T/kustomize.err" || { cat "$CM_T/kustomize.err"; fail "kubectl kustomize deploy/k8s-scaled failed"; }
    "$PY" - "$CM_T/rendered.yaml" <<'EOF' || fail "the rendered overlay (above)"
import sys, yaml
objs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
kinds = sorted(d["kind"] for d in objs)
assert kinds == ["Deployment", "PodDisruptionBudget", "Service", "Service", "StatefulSet"], kinds
dep = next(d for d in objs if d["kind"] == "Deployment")
assert dep["spec"]["replicas"] == 3 and dep["spec"]["strategy"]["type"] == "RollingUpdate"
vols = {v["name"]: v for v in dep["spec"]["template"]["spec"]["volumes"]}
assert set(vols["data"]) == {"name", "emptyDir"}, vols["data"]
assert vols["redis-auth"]["secret"]["secretName"] == "redis-auth"
env = {e["name"]: e.get("value") for e in dep["spec"]["template"]["spec"]["containers"][0]["env"]}
assert env["CIRCLEMAPD_STORE"].startswith("redis://") and "CIRCLEMAPD_WORKERS" in env, env
assert dep["spec"]["template"]["spec"]["containers"][0]["readinessProbe"]["httpGet"]["path"] == "/readyz"
print("ok   rendered: Deployment (3 replicas, RollingUpdate, emptyDir, readiness /readyz), PDB, Redis, no PVC")
EOF
    CM_CHECKS=$((CM_CHECKS + 1))
else
    note "kubectl not installed: the overlay is not rendered"
fi

# ---- live: Redis as the files run it, three daemons with compose's environment
PW=pw-$RANDOM$RANDOM
REDIS_FLAGS="--maxmemory-policy noeviction --requirepass $PW"
export REDISCLI_AUTH=$PW # redis-cli's password, for redis_lib.sh's ping
redis_start
printf '%s\n' "$PW" >"$CM_T/redis.password"
# shellcheck disable=SC1091
source "$CM_T/env.sh"
export CIRCLEMAPD_STORE="redis://127.0.0.1:$REDIS_PORT/0" CIRCLEMAPD_REDIS_PASSWORD_FILE="$CM_T/redis.password"
BASES=()
for n in 1 2 3; do
    start_daemon "$CM_T/data$n"
    BASES+=("$BASE")
    req GET /readyz
    expect_eq "daemon $n ready" "$CODE" 200
    req GET /v1/info
    expect_eq "daemon $n's store" "$(body_get store)" redis
done
unset CIRCLEMAPD_STORE CIRCLEMAPD_REDIS_PASSWORD_FILE
sample "$CM_T/s12.obj" 12
BASE=${BASES[0]}
submit_obj "$CM_T/s12.obj"
expect_eq "POST to daemon 1" "$CODE" 202
for n in 1 2; do
    BASE=${BASES[$n]}
    expect_eq "the job, asked on daemon $((n + 1))" "$(wait_final "$JOB")" succeeded
done
finish
