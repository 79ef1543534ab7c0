#!/usr/bin/env python3
"""Greedy set cover of a libFuzzer merge control file (coverage edges): writes the smallest
greedy set of corpus files covering every edge (at most CAP files, most-covering first), plus every
file whose name starts with KEEP prefixes (crash inputs), into OUT."""
import sys, os, shutil
ctl, out, cap = sys.argv[1], sys.argv[2], int(sys.argv[3])
keep_prefixes = ("crash-", "oom-", "timeout-", "regression-")
lines = open(ctl, errors="replace").read().split("\n")
n = int(lines[0]); paths = lines[2:2+n]
cov = {}
for l in lines[2+n:]:
    p = l.split()
    if len(p) >= 2 and p[0] in ("COV", "FT") :
        i = int(p[1]); key = p[0]
        cov.setdefault(i, {}).setdefault(key, set()).update(p[2:])
sizes = {i: os.path.getsize(paths[i]) for i in range(n) if os.path.exists(paths[i])}
sets = {i: cov.get(i, {}).get("COV", set()) for i in sizes}
chosen = [i for i in sizes if os.path.basename(paths[i]).startswith(keep_prefixes)]
covered = set().union(*[sets[i] for i in chosen]) if chosen else set()
allcov = set().union(*sets.values()) if sets else set()
cands = [i for i in sizes if i not in chosen and sizes[i] <= 256*1024]
while len(chosen) < cap:
    best, gain = None, 0
    for i in cands:
        g = len(sets[i] - covered)
        if g > gain or (g == gain and g > 0 and sizes[i] < sizes[best]):
            best, gain = i, g
    if best is None: break
    chosen.append(best); covered |= sets[best]; cands.remove(best)
os.makedirs(out, exist_ok=True)
for i in chosen:
    shutil.copy(paths[i], os.path.join(out, os.path.basename(paths[i])))
print(f"{len(chosen)} of {len(sizes)} files, {len(covered)} of {len(allcov)} edges, {sum(sizes[i] for i in chosen)} bytes")
