#!/usr/bin/env bash
# test_deploy_files.sh - the deployment files (Dockerfile, .dockerignore,
# deploy/systemd/, deploy/k8s/) agree with the daemon they deploy, checked
# without docker or a cluster:
#
#   * static: the Dockerfile's two bookworm-slim stages, a numeric non-root
#     USER, VOLUME = --data-dir, EXPOSE = the --listen port = the
#     HEALTHCHECK port, the image label and kustomize tag = `circlemapd
#     --version`; .dockerignore keeps every tracked source file; the unit's
#     hardening keys, StateDirectory as --data-dir and a TimeoutStopSec
#     longer than the drain; the k8s YAML parses, the kustomization lists
#     every manifest, one Recreate replica, probes and the Service on the
#     container's port, the PVC mounted at --data-dir, non-root read-only
#     root, a grace period longer than the drain; every --flag is one
#     `circlemapd --help` lists and every CIRCLEMAPD_* variable one it names;
#   * systemd-analyze verify passes with no warning (when systemd-analyze
#     exists; it is part of systemd, which containers often lack);
#   * the runtime stage's packages cover every shared library the built
#     circlemapd loads (dpkg's dependency closure of the installed packages);
#   * live: circlemapd started with the Dockerfile's ENTRYPOINT + ENV, the
#     unit's ExecStart + Environment and the Deployment's args + env (only
#     the listen port made 0 and the data directory a temporary one)
#     starts, applies the settings (/v1/info), answers the probe paths taken
#     from the files with 200, runs the HEALTHCHECK's own curl command
#     successfully (and that command fails on a path that 404s), and exits 0
#     on SIGTERM.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

SRC="${CM_SOURCE_DIR:?CM_SOURCE_DIR is set by ctest}"
for f in Dockerfile .dockerignore deploy/systemd/circlemapd.service deploy/systemd/circlemapd.env.example \
         deploy/k8s/kustomization.yaml deploy/k8s/deployment.yaml deploy/k8s/service.yaml deploy/k8s/pvc.yaml; do
    check "$f exists" test -f "$SRC/$f"
done

# PyYAML: python3-yaml (scripts/install-deps.sh); the first python3 on PATH
# may be another installation than Debian's, so try /usr/bin/python3 too.
PY=""
for p in python3 /usr/bin/python3; do
    if "$p" -c 'import yaml' 2>/dev/null; then PY="$p"; break; fi
done
[[ -n "$PY" ]] || fail "PyYAML is needed to read deploy/k8s/*.yaml (python3-yaml; scripts/install-deps.sh installs it)"

"$CM_DAEMON" --help >"$CM_T/help.txt" 2>&1 || fail "circlemapd --help failed"
VERSION=$("$CM_DAEMON" --version | awk '{print $2}')
[[ -n "$VERSION" ]] || fail "circlemapd --version printed no version"
export VERSION

# ---- static checks; writes the arguments and environments to start with
"$PY" - "$SRC" "$CM_T/help.txt" "$CM_T/facts.sh" <<'EOF' || fail "static checks of the deployment files (above)"
import fnmatch, json, math, os, re, shlex, subprocess, sys, urllib.parse
import yaml

src, help_path, facts_path = sys.argv[1:4]
helptext = open(help_path).read()
FLAGS = set(re.findall(r"^  --([a-z][a-z0-9-]*)", helptext, re.M))
ENVS = set(re.findall(r"env (CIRCLEMAPD_[A-Z0-9_]+)", helptext))
m = re.search(r"--drain-seconds .*\n.*default (\d+)", helptext)
DRAIN_DEFAULT = int(m.group(1)) if m else None
checks = 0
failed = []

def ok(cond, what):
    global checks
    checks += 1
    if not cond:
        failed.append(what)
        print("FAIL (static):", what, file=sys.stderr)
    return cond

ok(len(FLAGS) >= 10 and "listen" in FLAGS and "data-dir" in FLAGS, "--help lists the flags (got %s)" % sorted(FLAGS))
ok(DRAIN_DEFAULT is not None, "--help gives the --drain-seconds default")

def flags_known(args, where):
    """every --flag of args is in --help, and every flag has a value."""
    i = 0
    vals = {}
    while i < len(args):
        a = args[i]
        if not ok(a.startswith("--"), "%s: '%s' is not a --flag" % (where, a)):
            i += 1
            continue
        name, eq, v = a[2:].partition("=")
        ok(name in FLAGS, "%s: --%s is not a circlemapd flag" % (where, name))
        if not eq:
            ok(i + 1 < len(args), "%s: --%s has no value" % (where, name))
            v = args[i + 1] if i + 1 < len(args) else ""
            i += 1
        vals[name] = v
        i += 1
    return vals

def envs_known(names, where):
    for n in names:
        if n.startswith("CIRCLEMAPD_"):
            ok(n in ENVS, "%s: %s is not a variable circlemapd reads" % (where, n))

def for_test(args):
    """the same arguments with the listen port made 0 and the data
    directory a placeholder the shell replaces"""
    out, i = [], 0
    while i < len(args):
        a = args[i]
        name, eq, v = a[2:].partition("=")
        if not eq and i + 1 < len(args):
            v = args[i + 1]
            i += 1
        if name == "listen":
            v = v.rsplit(":", 1)[0] + ":0"
        elif name == "data-dir":
            v = "@DATA@"
        out += ["--" + name, v]
        i += 1
    return out

def port_of(listen, where="listen"):
    """the port of a HOST:PORT listen address with a numeric host"""
    m = re.fullmatch(r"(\[[0-9a-fA-F:]+\]|[0-9]{1,3}(\.[0-9]{1,3}){3}|localhost):([0-9]{1,5})", listen)
    ok(m is not None, "%s: '%s' is HOST:PORT with a numeric host" % (where, listen))
    return int(m.group(3)) if m else -1

facts = {}

# ---------------- Dockerfile
instrs = []
cur = ""
for line in open(os.path.join(src, "Dockerfile")):
    s = line.strip()
    if s.startswith("#") or (not s and not cur):
        continue
    if s.endswith("\\"):
        cur += s[:-1] + " "
        continue
    cur += s
    if cur.strip():
        op, _, rest = cur.strip().partition(" ")
        instrs.append((op.upper(), rest.strip()))
    cur = ""
args_default = {}
stages = []
for op, rest in instrs:
    if op == "ARG" and not stages:
        k, _, v = rest.partition("=")
        args_default[k] = v
    if op == "FROM":
        img = re.sub(r"\$\{(\w+)\}", lambda m: args_default.get(m.group(1), ""), rest.split()[0])
        stages.append({"image": img, "ins": []})
    elif stages:
        stages[-1]["ins"].append((op, rest))
ok(len(stages) >= 2, "Dockerfile: multi-stage (%d FROM)" % len(stages))
for st in stages:
    ok(st["image"] == "debian:bookworm-slim", "Dockerfile: stage image %s is debian:bookworm-slim" % st["image"])
final = stages[-1]["ins"]
def last(op):
    v = [r for o, r in final if o == op]
    return v[-1] if v else None
ok(all(o != "FROM" for o, _ in final), "Dockerfile: one final stage")
user = last("USER")
ok(user is not None and re.fullmatch(r"[1-9][0-9]*(:[0-9]+)?", user) is not None,
   "Dockerfile: numeric non-root USER in the final stage (got %r)" % user)
uid = int(user.split(":")[0]) if user and user.split(":")[0].isdigit() else -1
ep = json.loads(last("ENTRYPOINT") or "null")
ok(isinstance(ep, list) and ep and ep[0].endswith("circlemapd"), "Dockerfile: exec-form ENTRYPOINT runs circlemapd")
cmd = json.loads(last("CMD") or "[]")
d_args = (ep[1:] if isinstance(ep, list) else []) + (cmd if isinstance(cmd, list) else [])
dv = flags_known(d_args, "Dockerfile ENTRYPOINT")
ok("listen" in dv and "data-dir" in dv, "Dockerfile ENTRYPOINT sets --listen and --data-dir")
expose = [int(p.split("/")[0]) for o, r in final if o == "EXPOSE" for p in r.split()]
ok(len(expose) == 1, "Dockerfile: one EXPOSE (got %s)" % expose)
listen_port = port_of(dv.get("listen", ""), "Dockerfile --listen")
ok(expose == [listen_port], "Dockerfile: EXPOSE %s = --listen port %d" % (expose, listen_port))
vol = last("VOLUME")
vols = json.loads(vol) if vol and vol.startswith("[") else (vol or "").split()
ok(vols == [dv.get("data-dir")], "Dockerfile: VOLUME %s = --data-dir %s" % (vols, dv.get("data-dir")))
hc = last("HEALTHCHECK") or ""
hcm = re.search(r"\bCMD\s+(\[.*\])\s*$", hc)
ok(hcm is not None, "Dockerfile: exec-form HEALTHCHECK CMD (got %r)" % hc)
hc_cmd = json.loads(hcm.group(1)) if hcm else []
urls = [a for a in hc_cmd if a.startswith("http://")]
ok(len(urls) == 1, "Dockerfile: HEALTHCHECK has one http:// URL (got %s)" % urls)
u = urllib.parse.urlsplit(urls[0] if urls else "http://x:1/")
ok(u.hostname in ("127.0.0.1", "localhost"), "Dockerfile: HEALTHCHECK probes loopback (got %s)" % u.hostname)
ok(u.port == listen_port, "Dockerfile: HEALTHCHECK port %s = --listen port %d" % (u.port, listen_port))
ok(hc_cmd[:1] == ["curl"] and any(re.fullmatch(r"-[a-zA-Z]*f[a-zA-Z]*", a) or a == "--fail" for a in hc_cmd),
   "Dockerfile: HEALTHCHECK is curl with --fail (an HTTP error must fail it)")
d_env = {}
for o, r in final:
    if o == "ENV":
        k, _, v = r.partition("=")
        d_env[k.strip()] = v.strip().strip('"')
envs_known(d_env, "Dockerfile ENV")
facts["DOCKER_ARGS"] = for_test(d_args)
facts["DOCKER_ENV"] = ["%s=%s" % kv for kv in d_env.items()]
facts["DOCKER_HEALTH_PATH"] = [u.path]
facts["DOCKER_DRAIN"] = [dv.get("drain-seconds", d_env.get("CIRCLEMAPD_DRAIN_SECONDS", DRAIN_DEFAULT))]
facts["DOCKER_HEALTH_CMD"] = hc_cmd
facts["DOCKER_UID"] = [str(uid)]
# runtime packages of the final stage's apt-get install
pk = []
for o, r in final:
    if o == "RUN" and "apt-get install" in r:
        after = r.split("apt-get install", 1)[1].split("&&")[0]
        pk += [w for w in after.split() if not w.startswith("-")]
ok("libmicrohttpd12" in pk and "libcholmod3" in pk, "Dockerfile: the runtime stage installs libmicrohttpd12 and libcholmod3 (got %s)" % pk)
ok("curl" in pk, "Dockerfile: the runtime stage installs curl for the HEALTHCHECK")
ok(not any(p.endswith("-dev") for p in pk), "Dockerfile: no -dev package in the runtime stage (%s)" % pk)
facts["RUNTIME_PACKAGES"] = pk
labels_txt = " ".join(r for o, r in final if o == "LABEL")
mv = re.search(r'org\.opencontainers\.image\.version="?([^"\s]+)', labels_txt)
ok(mv is not None and mv.group(1) == os.environ["VERSION"],
   "Dockerfile: image version label %s = circlemapd --version %s" % (mv and mv.group(1), os.environ["VERSION"]))

# ---------------- .dockerignore keeps every tracked source file
pats = [p.strip().strip("/") for p in open(os.path.join(src, ".dockerignore"))
        if p.strip() and not p.lstrip().startswith("#")]
def ignored(rel):
    parts = rel.split("/")
    for i in range(1, len(parts) + 1):
        pre = "/".join(parts[:i])
        for p in pats:
            if p.startswith("!"):
                continue
            # Docker's `*` stops at `/`; `**/x` matches x at any depth
            rx = "^" + re.escape(p).replace(r"\*\*/", "(.*/)?").replace(r"\*", "[^/]*").replace(r"\?", "[^/]") + "$"
            if re.match(rx, pre):
                return True
    return False
try:
    tracked = subprocess.run(["git", "-C", src, "ls-files"], capture_output=True, text=True, check=True).stdout.split()
except Exception:
    tracked = []
if not tracked:  # not a git checkout: the source directories as they are
    for top in ("CMakeLists.txt", "core", "api", "cli", "server", "tools", "bench", "scripts"):
        for dp, dn, fn in os.walk(os.path.join(src, top)):
            tracked += [os.path.relpath(os.path.join(dp, f), src) for f in fn]
        if os.path.isfile(os.path.join(src, top)):
            tracked.append(top)
needed = [f for f in tracked if f == "CMakeLists.txt" or f.split("/")[0] in ("core", "api", "cli", "server", "tools", "bench", "scripts")]
ok(len(needed) > 20, ".dockerignore check sees the sources (%d files)" % len(needed))
dropped = [f for f in needed if ignored(f)]
ok(not dropped, ".dockerignore excludes sources the build needs: %s" % dropped[:5])
ok(ignored(".git") and ignored("build-x/circlemapd") and ignored("data/jobs/x"),
   ".dockerignore excludes .git, build*/ and data/")

# ---------------- systemd unit
unit = {}
for line in open(os.path.join(src, "deploy/systemd/circlemapd.service")):
    s = line.strip()
    if not s or s[0] in "#;" or s.startswith("["):
        continue
    k, _, v = s.partition("=")
    unit.setdefault(k.strip(), []).append(v.strip())
def u1(k):
    return unit.get(k, [None])[-1]
exec_start = shlex.split(u1("ExecStart") or "")
ok(exec_start[:1] and exec_start[0].startswith("/") and exec_start[0].endswith("/circlemapd"),
   "unit: ExecStart runs an absolute circlemapd path (got %s)" % exec_start[:1])
uv = flags_known(exec_start[1:], "unit ExecStart")
state = u1("StateDirectory")
ok(state == "circlemapd", "unit: StateDirectory=circlemapd (got %s)" % state)
ok(uv.get("data-dir") in ("${STATE_DIRECTORY}", "$STATE_DIRECTORY", "/var/lib/%s" % state, "%S/" + str(state)),
   "unit: --data-dir is the state directory (got %s)" % uv.get("data-dir"))
for k, want in (("NoNewPrivileges", "yes"), ("ProtectSystem", "strict"), ("Restart", "on-failure"),
                ("ProtectHome", "yes"), ("PrivateTmp", "yes")):
    ok(u1(k) == want, "unit: %s=%s (got %s)" % (k, want, u1(k)))
ok(u1("DynamicUser") == "yes" or (u1("User") not in (None, "", "root", "0")),
   "unit: DynamicUser=yes or a non-root User=")
ok(any(v.startswith("-") for v in unit.get("EnvironmentFile", [])), "unit: an optional EnvironmentFile=-...")
tss = u1("TimeoutStopSec") or "0"
mt = re.fullmatch(r"(\d+)\s*(s|min|m)?", tss)
tss_s = (int(mt.group(1)) * (60 if mt.group(2) in ("min", "m") else 1)) if mt else 0
unit_env = dict(e.split("=", 1) for v in unit.get("Environment", []) for e in shlex.split(v))
envs_known(unit_env, "unit Environment")
unit_drain = int(uv.get("drain-seconds", unit_env.get("CIRCLEMAPD_DRAIN_SECONDS", DRAIN_DEFAULT or 0)))
ok(tss_s >= unit_drain + 10, "unit: TimeoutStopSec %s leaves the %d s drain 10 s of margin" % (tss, unit_drain))
if "CIRCLEMAPD_LISTEN" in unit_env:
    l = unit_env["CIRCLEMAPD_LISTEN"]
    port_of(l, "unit CIRCLEMAPD_LISTEN")
    unit_env["CIRCLEMAPD_LISTEN"] = l.rsplit(":", 1)[0] + ":0"
facts["UNIT_ARGS"] = for_test([a.replace("${STATE_DIRECTORY}", "@DATA@") for a in exec_start[1:]])
facts["UNIT_ENV"] = ["%s=%s" % kv for kv in unit_env.items()]
facts["UNIT_EXEC"] = [exec_start[0] if exec_start else ""]
facts["UNIT_DRAIN"] = [unit_drain]
# the example environment file: every variable (set or commented out) is real
ex_names, ex_set = [], {}
for line in open(os.path.join(src, "deploy/systemd/circlemapd.env.example")):
    m = re.match(r"^#?\s*(CIRCLEMAPD_[A-Z0-9_]+)=(.*)$", line.strip())
    if m:
        ex_names.append(m.group(1))
        if not line.startswith("#"):
            ex_set[m.group(1)] = m.group(2)
ok(len(ex_names) >= 10, "env example: names the settings (%d)" % len(ex_names))
envs_known(ex_names, "circlemapd.env.example")
ok("CIRCLEMAPD_DATA_DIR" not in ex_set, "env example: does not set the data directory (the unit's flag wins)")
facts["UNIT_ENV"] += ["%s=%s" % kv for kv in ex_set.items()]
if "drain-seconds" not in uv and "CIRCLEMAPD_DRAIN_SECONDS" in ex_set:
    facts["UNIT_DRAIN"] = [ex_set["CIRCLEMAPD_DRAIN_SECONDS"]]
    ok(tss_s >= int(ex_set["CIRCLEMAPD_DRAIN_SECONDS"]) + 10, "env example: its drain fits TimeoutStopSec %s" % tss)

# ---------------- Kubernetes
kdir = os.path.join(src, "deploy/k8s")
docs = {}
for fn in sorted(os.listdir(kdir)):
    if fn.endswith((".yaml", ".yml")):
        with open(os.path.join(kdir, fn)) as f:
            docs[fn] = [d for d in yaml.safe_load_all(f) if d is not None]
kust = docs.get("kustomization.yaml", [{}])[0]
ok(sorted(kust.get("resources", [])) == sorted(f for f in docs if f != "kustomization.yaml"),
   "kustomization lists every manifest (%s vs %s)" % (kust.get("resources"), sorted(docs)))
tags = [i.get("newTag") for i in kust.get("images", [])]
ok(tags == [os.environ["VERSION"]], "kustomization: image tag %s = circlemapd --version %s" % (tags, os.environ["VERSION"]))
objs = [d for f, ds in docs.items() if f != "kustomization.yaml" for d in ds]
by_kind = {}
for d in objs:
    ok("apiVersion" in d and "kind" in d and "name" in d.get("metadata", {}), "k8s: %s has apiVersion/kind/metadata.name" % d.get("kind"))
    by_kind.setdefault(d.get("kind"), []).append(d)
ok(sorted(by_kind) == ["Deployment", "PersistentVolumeClaim", "Service"], "k8s: a Deployment, a Service and a PVC (got %s)" % sorted(by_kind))
dep = by_kind.get("Deployment", [{}])[0]
svc = by_kind.get("Service", [{}])[0]
pvc = by_kind.get("PersistentVolumeClaim", [{}])[0]
spec = dep.get("spec", {})
ok(spec.get("replicas") == 1, "Deployment: replicas 1 (the local store has one writer)")
ok(spec.get("strategy", {}).get("type") == "Recreate", "Deployment: Recreate strategy (no two pods on the store)")
pod = spec.get("template", {}).get("spec", {})
labels = spec.get("template", {}).get("metadata", {}).get("labels", {})
sel = spec.get("selector", {}).get("matchLabels", {})
ok(sel and all(labels.get(k) == v for k, v in sel.items()), "Deployment: selector matches the pod labels")
cs = pod.get("containers", [])
ok(len(cs) == 1, "Deployment: one container")
c = cs[0] if cs else {}
k_args = list(c.get("args", []))
if c.get("command"):
    ok(c["command"][0].endswith("circlemapd"), "Deployment: command runs circlemapd")
    k_args = list(c["command"][1:]) + k_args
else:
    k_args = d_args[:] + k_args  # the image's ENTRYPOINT
kv = flags_known(k_args, "Deployment args")
k_port = port_of(kv.get("listen", dv.get("listen", "")), "Deployment --listen")
ports = {p.get("name"): p.get("containerPort") for p in c.get("ports", [])}
ok(list(ports.values()) == [k_port], "Deployment: containerPort %s = --listen port %d" % (list(ports.values()), k_port))
def resolve(port):
    return ports.get(port) if isinstance(port, str) else port
probes = {}
for kind in ("livenessProbe", "readinessProbe", "startupProbe"):
    p = c.get(kind)
    if kind != "startupProbe":
        ok(p is not None, "Deployment: has a %s" % kind)
    if p:
        g = p.get("httpGet", {})
        ok(resolve(g.get("port")) == k_port, "Deployment: %s port %s is the daemon's %d" % (kind, g.get("port"), k_port))
        ok(str(g.get("path", "")).startswith("/"), "Deployment: %s has an HTTP path" % kind)
        probes[kind] = g.get("path", "")
ok(probes.get("livenessProbe") != probes.get("readinessProbe"),
   "Deployment: readiness is not the liveness path (it must turn 503 when the daemon cannot take jobs)")
facts["K8S_PROBES"] = list(probes.values())
mounts = {m.get("name"): m.get("mountPath") for m in c.get("volumeMounts", [])}
vols = {v.get("name"): v for v in pod.get("volumes", [])}
data_dir = kv.get("data-dir")
mname = [n for n, pth in mounts.items() if pth == data_dir]
ok(len(mname) == 1, "Deployment: a volume is mounted at --data-dir %s (mounts %s)" % (data_dir, mounts))
claim = vols.get(mname[0] if mname else None, {}).get("persistentVolumeClaim", {}).get("claimName")
ok(claim == pvc.get("metadata", {}).get("name"), "Deployment: the data volume is the PVC (%s)" % claim)
ok("ReadWriteOnce" in pvc.get("spec", {}).get("accessModes", []), "PVC: ReadWriteOnce")
psc, csc = pod.get("securityContext", {}), c.get("securityContext", {})
ok(psc.get("runAsNonRoot") is True or csc.get("runAsNonRoot") is True, "Deployment: runAsNonRoot")
ok(csc.get("runAsUser", psc.get("runAsUser")) == uid, "Deployment: runAsUser = the image's USER %d" % uid)
ok(csc.get("readOnlyRootFilesystem") is True, "Deployment: readOnlyRootFilesystem")
ok(csc.get("allowPrivilegeEscalation") is False, "Deployment: allowPrivilegeEscalation false")
ok("ALL" in csc.get("capabilities", {}).get("drop", []), "Deployment: drops all capabilities")
ok(pod.get("enableServiceLinks") is False, "Deployment: enableServiceLinks false (no CIRCLEMAPD_PORT=tcp://... variables)")
res = c.get("resources", {})
ok("limits" in res and "requests" in res and "memory" in res["limits"], "Deployment: resource requests and limits")
def cpu(q):
    q = str(q)
    return float(q[:-1]) / 1000 if q.endswith("m") else float(q)
k_env, expect_info = {}, {}
for e in c.get("env", []):
    n = e.get("name")
    if "value" in e:
        k_env[n] = str(e["value"])
    else:
        rf = e.get("valueFrom", {}).get("resourceFieldRef", {})
        ok(rf.get("resource") == "limits.cpu", "Deployment: %s comes from a value or limits.cpu" % n)
        k_env[n] = str(math.ceil(cpu(res.get("limits", {}).get("cpu", "1")) / cpu(rf.get("divisor", "1"))))
envs_known(k_env, "Deployment env")
# a flag wins over its variable, the variable over the default
k_drain = int(kv.get("drain-seconds", k_env.get("CIRCLEMAPD_DRAIN_SECONDS", DRAIN_DEFAULT or 0)))
facts["K8S_DRAIN"] = [k_drain]
ok(int(pod.get("terminationGracePeriodSeconds", 30)) >= k_drain + 10,
   "Deployment: terminationGracePeriodSeconds %s leaves the %d s drain 10 s of margin" % (pod.get("terminationGracePeriodSeconds"), k_drain))
facts["K8S_ARGS"] = for_test(k_args)
facts["K8S_ENV"] = ["%s=%s" % kv_ for kv_ in k_env.items()]
facts["K8S_WORKERS"] = [k_env.get("CIRCLEMAPD_WORKERS", "")]
facts["K8S_MAX_FACES"] = [k_env.get("CIRCLEMAPD_MAX_FACES", "")]
sp = svc.get("spec", {})
ok(sp.get("selector") and all(labels.get(k) == v for k, v in sp["selector"].items()), "Service: selector matches the pod labels")
ok([resolve(p.get("targetPort", p.get("port"))) for p in sp.get("ports", [])] == [k_port], "Service: targets the daemon's port %d" % k_port)

with open(facts_path, "w") as f:
    for k, v in facts.items():
        f.write("%s=(%s)\n" % (k, " ".join(shlex.quote(str(x)) for x in v)))
    f.write("STATIC_CHECKS=%d\n" % checks)
print("static checks: %d, failed: %d" % (checks, len(failed)))
sys.exit(1 if failed else 0)
EOF
source "$CM_T/facts.sh"
CM_CHECKS=$((CM_CHECKS + STATIC_CHECKS))

# ---- systemd-analyze verify (on a copy whose ExecStart is the built daemon)
if command -v systemd-analyze >/dev/null 2>&1; then
    mkdir -p "$CM_T/unit"
    sed "s#^ExecStart=${UNIT_EXEC[0]}#ExecStart=$CM_DAEMON#" "$SRC/deploy/systemd/circlemapd.service" >"$CM_T/unit/circlemapd.service"
    check "the unit copy runs the built daemon" grep -q "^ExecStart=$CM_DAEMON " "$CM_T/unit/circlemapd.service"
    systemd-analyze verify "$CM_T/unit/circlemapd.service" >"$CM_T/verify.out" 2>&1
    rc=$?
    cat "$CM_T/verify.out"
    expect_eq "systemd-analyze verify exit status" "$rc" 0
    # unknown keys and bad values are only warnings (exit 0), naming the file
    check "systemd-analyze verify: no warning about the unit" bash -c "! grep -q 'circlemapd.service' '$CM_T/verify.out'"
else
    note "systemd-analyze not found (no systemd here): the unit file is checked statically only"
fi

# ---- the runtime stage's packages provide every library circlemapd loads
if command -v dpkg-query >/dev/null 2>&1 && command -v ldd >/dev/null 2>&1; then
    ldd "$CM_DAEMON" >"$CM_T/ldd.txt" || fail "ldd $CM_DAEMON failed"
    "$PY" - "$CM_T/ldd.txt" "${RUNTIME_PACKAGES[@]}" <<'EOF' || fail "the Dockerfile's runtime packages miss a library of circlemapd (above)"
import os, re, subprocess, sys
libs = [m.group(1) for m in re.finditer(r"=> (/\S+)", open(sys.argv[1]).read())]
want = sys.argv[2:]
def q(fmt, *pk):
    r = subprocess.run(["dpkg-query", "-W", "-f", fmt] + list(pk), capture_output=True, text=True)
    return r.stdout
# installed packages: name -> (depends, provides, priority, essential)
info = {}
for line in q("${Package}\t${Status}\t${Depends}, ${Pre-Depends}\t${Provides}\t${Priority}\t${Essential}\n").splitlines():
    name, status, dep, prov, prio, ess = (line.split("\t") + [""] * 6)[:6]
    if status.endswith(" installed"):
        info[name] = (dep, prov, prio, ess)
providers = {}
for n, (_, prov, _, _) in info.items():
    for p in prov.split(","):
        if p.strip():
            providers.setdefault(p.split()[0].split(":")[0], []).append(n)
closure, todo = set(), [w for w in want if w in info]
missing_pk = [w for w in want if w not in info]
while todo:
    p = todo.pop()
    if p in closure:
        continue
    closure.add(p)
    for clause in info[p][0].split(","):
        alts = [a.split()[0].split(":")[0] for a in clause.split("|") if a.strip()]
        for a in alts:
            cands = ([a] if a in info else []) + providers.get(a, [])
            if cands:
                todo += cands
                break
base = {n for n, (_, _, prio, ess) in info.items() if prio == "required" or ess == "yes"}
bad = []
for lib in libs:
    real = os.path.realpath(lib)
    out = ""
    for path in (lib, real, real.replace("/usr/lib/", "/lib/", 1), lib.replace("/usr/lib/", "/lib/", 1)):
        r = subprocess.run(["dpkg-query", "-S", path], capture_output=True, text=True)
        if r.returncode == 0:
            out = r.stdout
            break
    pk = out.split(":")[0].strip() if out else None
    if pk is None:
        bad.append("%s (no package owns it)" % lib)
    elif re.match(r"lib(asan|ubsan|lsan|tsan)\d", pk):
        continue  # the sanitizer runtime of an instrumented test build, not of the image
    elif pk not in closure and pk not in base:
        bad.append("%s (%s)" % (lib, pk))
if missing_pk:
    print("note: not installed here, so their dependencies are not followed: %s" % missing_pk)
print("runtime libraries: %d loaded, %d packages in the runtime closure" % (len(libs), len(closure)))
for b in bad:
    print("FAIL: circlemapd loads %s, which the runtime stage does not install" % b, file=sys.stderr)
sys.exit(1 if bad or not libs else 0)
EOF
    CM_CHECKS=$((CM_CHECKS + 1))
else
    note "dpkg-query/ldd not found (not Debian): the runtime package list is not checked against the binary"
fi

# ---- live: each file's arguments and environment start the daemon
# start_config NAME ARGS-ARRAY ENV-ARRAY: start_daemon with those arguments
# (@DATA@ = a fresh data directory) and variables; the variables are only
# set for the daemon. Checks the listen address and data directory the
# daemon reports against the ones the file gives.
start_config() {
    local name="$1" a
    local -n args_ref="$2" env_ref="$3"
    local dir="$CM_T/$name-data"
    local -a args=()
    for a in "${args_ref[@]}"; do args+=("${a//@DATA@/$dir}"); done
    [[ ${#env_ref[@]} -gt 0 ]] && export "${env_ref[@]}"
    start_daemon "$dir" "${args[@]}"
    for a in "${env_ref[@]}"; do unset "${a%%=*}"; done
    local listen=127.0.0.1:0 i
    for ((i = 0; i < ${#args[@]}; i++)); do [[ "${args[i]}" == --listen ]] && listen="${args[i + 1]}"; done
    check "$name: the daemon listens on $listen" grep -q "\"event\":\"listening\".*\"listen\":\"$listen\"" "$DAEMON_LOG"
    check "$name: the daemon uses the data directory" grep -q "\"data_dir\":\"$dir\"" "$DAEMON_LOG"
}
# stop_config NAME DRAIN-SECONDS: SIGTERM, exit 0, and the drain took the file's setting
stop_config() {
    stop_daemon TERM
    expect_eq "$1: exit status after SIGTERM" "$DAEMON_RC" 0
    check "$1: drains for $2 s" grep -q "\"event\":\"drain.start\".*\"drain_seconds\":$2\(\.0\)\{0,1\}[,}]" "$DAEMON_LOG"
}
probe() { # probe PATH WHAT: 200 from the running daemon
    req GET "$1"
    expect_eq "$2: GET $1" "$CODE" 200
}

# Docker: ENTRYPOINT + ENV, then the HEALTHCHECK command itself
start_config docker DOCKER_ARGS DOCKER_ENV
probe "${DOCKER_HEALTH_PATH[0]}" "Dockerfile HEALTHCHECK path"
hc=()
bad_hc=()
for a in "${DOCKER_HEALTH_CMD[@]}"; do
    if [[ "$a" == http://* ]]; then
        a=$(sed -E "s#^(http://[^:/]+):[0-9]+#\1:$PORT#" <<<"$a")
        bad_hc+=("${a%"${DOCKER_HEALTH_PATH[0]}"}/no-such-path")
    else
        bad_hc+=("$a")
    fi
    hc+=("$a")
done
check "the HEALTHCHECK command succeeds against the daemon (${hc[*]})" "${hc[@]}"
if "${bad_hc[@]}" 2>/dev/null; then
    fail "the HEALTHCHECK command succeeds on a 404 (${bad_hc[*]}): it would never report unhealthy"
fi
CM_CHECKS=$((CM_CHECKS + 1))
stop_config Dockerfile "${DOCKER_DRAIN[0]}"

# systemd: ExecStart + Environment (+ the example file's uncommented lines)
start_config systemd UNIT_ARGS UNIT_ENV
probe /healthz "systemd configuration"
probe /readyz "systemd configuration"
stop_config systemd "${UNIT_DRAIN[0]}"

# Kubernetes: command/args + env (CIRCLEMAPD_WORKERS from the CPU limit)
start_config k8s K8S_ARGS K8S_ENV
for p in "${K8S_PROBES[@]}"; do probe "$p" "Deployment probe"; done
req GET /v1/info
if [[ -n "${K8S_WORKERS[0]}" ]]; then
    expect_eq "Deployment: workers from the CPU limit" "$(body_get limits.workers)" "${K8S_WORKERS[0]}"
fi
if [[ -n "${K8S_MAX_FACES[0]}" ]]; then
    expect_eq "Deployment: CIRCLEMAPD_MAX_FACES applied" "$(body_get limits.max_faces)" "${K8S_MAX_FACES[0]}"
fi
# a job through the Deployment's configuration: its limits take a plain mesh
sample "$CM_T/s8.obj" 8
submit_obj "$CM_T/s8.obj" "" -H 'Prefer: wait=30'
expect_eq "Deployment configuration: a job succeeds" "$(body_get state)" "succeeded"
stop_config Deployment "${K8S_DRAIN[0]}"

# kubectl, when present, renders the kustomization (offline, no cluster)
if command -v kubectl >/dev/null 2>&1; then
    kubectl kustomize "$SRC/deploy/k8s" >"$CM_T/rendered.yaml" 2>"$CM_T/kustomize.err" || { cat "$CM_T/kustomize.err"; fail "kubectl kustomize deploy/k8s failed"; }
    expect_eq "kubectl kustomize renders three objects" "$(grep -c '^kind:' "$CM_T/rendered.yaml")" 3
else
    note "kubectl not found: the kustomization is checked by the YAML checks above only"
fi
finish
