#!/usr/bin/env python3
"""bff_side_by_side.py - circlemap and BFF alternately on each mesh, in one run.

    bench/bff_side_by_side.py [--runs N] [--min-faces F] [--markdown FILE] [MESH ...]

Each mesh (a name in ../shared/data/meshes, or a path to an OBJ or .obj.gz)
is run as whole processes, read to written, alternating the two programs:
one warm-up of each, then RUNS pairs (default 5). Wall time and peak RSS
come from os.wait4 of each child (no /usr/bin/time in between). The table
gives the medians and their ratios, circlemap / BFF, which are the only
speed figures that mean anything on a shared machine.

What each program is asked, so that both make the same kind of map:
- a mesh that is one disk: circlemap --charts single (the one-chart map
  with natural boundary, what BFF's default makes of a disk), BFF's default;
- any other mesh (--charts single refuses it): both defaults (circlemap's
  atlas of charts, BFF's cones, cuts and its own packing).

Default meshes: every OBJ in ../shared/data/meshes with at least
--min-faces faces (default 5000). CIRCLEMAP names the binary (default
build/circlemap), BFF the peer (default ../shared/peers/bff/bin/
bff-command-line, built by its build.sh when missing).
"""
import argparse
import gzip
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared")
DATA = os.path.join(SHARED, "data", "meshes")
BFF_DIR = os.path.join(SHARED, "peers", "bff")


def run(cmd):
    """(wall seconds, peak RSS MiB, exit status) of one child process."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    err = p.stderr.read().decode(errors="replace")
    p.stderr.close()
    p.returncode = os.waitstatus_to_exitcode(status)
    return wall, ru.ru_maxrss / 1024.0, p.returncode, err


def faces_of(path):
    opener = gzip.open if path.endswith(".gz") else open
    n = 0
    with opener(path, "rt", errors="replace") as f:
        for line in f:
            if line.startswith("f "):
                n += 1
    return n


def resolve(name):
    if os.path.isfile(name):
        return name
    for ext in (".obj", ".obj.gz"):
        p = os.path.join(DATA, name + ext)
        if os.path.isfile(p):
            return p
    sys.exit("bff_side_by_side: no mesh %s" % name)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("meshes", nargs="*")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--min-faces", type=int, default=5000)
    ap.add_argument("--markdown")
    a = ap.parse_args()
    cm = os.environ.get("CIRCLEMAP", os.path.join(ROOT, "build", "circlemap"))
    bff = os.environ.get("BFF", os.path.join(BFF_DIR, "bin", "bff-command-line"))
    if not os.access(cm, os.X_OK):
        sys.exit("bff_side_by_side: no circlemap at %s (set CIRCLEMAP)" % cm)
    if not os.access(bff, os.X_OK):
        subprocess.run([os.path.join(BFF_DIR, "build.sh")], stdout=sys.stderr, check=False)
        if not os.access(bff, os.X_OK):
            sys.exit("bff_side_by_side: no BFF at %s (../shared/peers/bff/build.sh)" % bff)
    if a.meshes:
        paths = [resolve(m) for m in a.meshes]
    else:
        if not os.path.isdir(DATA):
            print("bff_side_by_side: %s not found (skipped)" % DATA)
            return 77
        paths = sorted(os.path.join(DATA, f) for f in os.listdir(DATA) if f.endswith(".obj"))
        paths = [p for p in paths if faces_of(p) >= a.min_faces]
    tmp = tempfile.mkdtemp(prefix="bff-sbs-")
    rows = []
    for path in paths:
        name = os.path.basename(path)
        for ext in (".gz", ".obj"):
            if name.endswith(ext):
                name = name[: -len(ext)]
        src = path
        if path.endswith(".gz"):
            src = os.path.join(tmp, name + ".obj")
            with gzip.open(path, "rb") as f, open(src, "wb") as g:
                g.write(f.read())
        nf = faces_of(src)
        out_cm, out_bff = (os.path.join(tmp, name + s) for s in (".cm.obj", ".bff.obj"))
        # a mesh that is one disk is mapped as one chart (what BFF's default
        # makes of a disk); --charts single refuses any other mesh
        cm_cmd = [cm, src, out_cm, "-q", "--charts", "single"]
        w, m, rc, err = run(cm_cmd)
        one_disk = rc == 0
        if not one_disk:
            cm_cmd = cm_cmd[:4]
        bff_cmd = [bff, src, out_bff]
        times = {"cm": [], "bff": []}
        mem = {"cm": [], "bff": []}
        ok = True
        for i in range(a.runs + 1):
            for tag, cmd in (("cm", cm_cmd), ("bff", bff_cmd)):
                w, m, rc, err = run(cmd)
                if rc != 0:
                    print("%s: %s failed (%d): %s" % (name, tag, rc, err.strip()[-300:]), file=sys.stderr)
                    ok = False
                    break
                if i > 0:  # the first pair warms the page cache
                    times[tag].append(w)
                    mem[tag].append(m)
            if not ok:
                break
        if not ok:
            continue
        r = {"mesh": name, "faces": nf, "mode": "one disk" if one_disk else "atlas",
             "cm_s": statistics.median(times["cm"]), "bff_s": statistics.median(times["bff"]),
             "cm_mib": statistics.median(mem["cm"]), "bff_mib": statistics.median(mem["bff"]),
             "load": os.getloadavg()[0]}
        r["ratio"] = r["cm_s"] / r["bff_s"]
        r["mem_ratio"] = r["cm_mib"] / r["bff_mib"]
        rows.append(r)
        print("%-16s %7d %-8s cm %.3f s %.1f MiB  bff %.3f s %.1f MiB  ratio %.3f  memory %.3f  (load %.2f)" %
              (name, nf, r["mode"], r["cm_s"], r["cm_mib"], r["bff_s"], r["bff_mib"], r["ratio"], r["mem_ratio"],
               r["load"]), flush=True)
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write("| mesh | faces | circlemap's map | circlemap s | BFF s | ratio to BFF, same run | "
                    "circlemap MiB | BFF MiB | memory ratio |\n|---|---:|---|---:|---:|---:|---:|---:|---:|\n")
            for r in rows:
                f.write("| %s | %d | %s | %.3f | %.3f | **%.2f** | %.1f | %.1f | %.2f |\n" %
                        (r["mesh"], r["faces"], r["mode"], r["cm_s"], r["bff_s"], r["ratio"], r["cm_mib"],
                         r["bff_mib"], r["mem_ratio"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
