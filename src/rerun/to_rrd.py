"""Turns one tacdiff trial trace or one dataset episode into a Rerun recording.

`tacdiff run --rerun` and `tacdiff dataset view` write a per-tick CSV (the `--trace` columns; an
episode has a subset of them) and a JSON of what the CSV cannot hold (the object's geometry, the
true hole pose, the tree's node status changes), then run this script with Rerun's own Python SDK
(`rerun-sdk` 0.36.3 in .runtime/rerun/venv, made by src/rerun/setup-rerun-sdk.sh). tacdiff
embeds this file and feeds it to that Python on stdin; run by hand it takes the same arguments:

    .runtime/rerun/venv/bin/python src/rerun/to_rrd.py --trace T.csv --meta T.json --out T.rrd

The 3D scene is the nominal hole frame (z into the hole, so "down"); lengths in m, forces in N.
See doc/rerun.md for the entity paths.
"""

import argparse
import csv
import json
import re
import sys

# Arrow length per newton of force [m/N]: 20 N draws 40 mm, about the peg's size.
FORCE_ARROW_M_PER_N = 0.002
AXES = ["x", "y", "z"]
WRENCH = ["fx", "fy", "fz", "tx", "ty", "tz"]
STIFFNESS = ["x", "y", "z", "rx", "ry", "rz"]
TEXT_COLUMNS = ("primitive", "phase")


def fail(message):
    print(f"error: {message}", file=sys.stderr)
    sys.exit(2)


def read_csv(path):
    """Columns by name: numbers as float64 arrays, `primitive` and `phase` as lists of str."""
    import numpy as np

    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    if len(rows) < 2:
        fail(f"{path}: no ticks (a header and at least one row are needed)")
    header = rows[0]
    body = rows[1:]
    cols = {}
    for j, name in enumerate(header):
        values = []
        for i, r in enumerate(body):
            if len(r) != len(header):
                fail(f"{path}:{i + 2}: {len(r)} fields where the header has {len(header)}")
            values.append(r[j])
        if name in TEXT_COLUMNS:
            cols[name] = values
            continue
        try:
            cols[name] = np.array([float(v) for v in values])
        except ValueError:
            bad = next(i for i, v in enumerate(values) if not is_number(v))
            fail(f"{path}:{bad + 2}: field `{name}`: `{values[bad]}` is not a number")
    return cols


def is_number(v):
    try:
        float(v)
        return True
    except ValueError:
        return False


def quaternions(rotvec):
    """Rotation vectors [rad] (n x 3) as quaternions x, y, z, w (n x 4)."""
    import numpy as np

    angle = np.linalg.norm(rotvec, axis=1)
    half = 0.5 * angle
    # sin(a/2)/a, with its limit 1/2 at a = 0.
    safe = np.where(angle > 1e-12, angle, 1.0)
    k = np.where(angle > 1e-12, np.sin(half) / safe, 0.5)
    return np.column_stack([rotvec * k[:, None], np.cos(half)])


def prism_mesh(pieces, z0, z1):
    """Convex polygons [[x, y], ...] extruded from z0 to z1: vertices and triangles."""
    verts, tris = [], []
    for poly in pieces:
        n = len(poly)
        base = len(verts)
        verts += [[x, y, z0] for x, y in poly] + [[x, y, z1] for x, y in poly]
        for k in range(1, n - 1):
            tris.append([base, base + k + 1, base + k])
            tris.append([base + n, base + n + k, base + n + k + 1])
        for k in range(n):
            a, b = base + k, base + (k + 1) % n
            tris += [[a, b, b + n], [a, b + n, a + n]]
    return verts, tris


def outlines(pieces, z0, z1):
    """Wireframe of convex polygons extruded from z0 to z1: loops at both ends and the edges."""
    strips = []
    for poly in pieces:
        for z in (z0, z1):
            strips.append([[x, y, z] for x, y in poly] + [[poly[0][0], poly[0][1], z]])
        strips += [[[x, y, z0], [x, y, z1]] for x, y in poly]
    return strips


def entity_part(text):
    return re.sub(r"[^A-Za-z0-9_-]+", "_", text).strip("_") or "node"


def log_scene(rr, rec, meta):
    """The static geometry: the hole (at its true pose) and the peg (in the TCP frame)."""
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    obj = meta.get("object")
    offset = meta.get("hole_offset")
    if offset is not None:
        import numpy as np

        q = quaternions(np.array([offset[3:6]]))[0]
        rec.log("world/hole", rr.Transform3D(translation=offset[0:3], quaternion=q), static=True)
    if obj is None:
        return
    depth = obj["hole_depth_m"]
    rec.log(
        "world/hole/walls",
        rr.LineStrips3D(outlines(obj["hole"], 0.0, depth), colors=[[120, 160, 220]], radii=0.0002),
        static=True,
    )
    xs = [p[0] for piece in obj["hole"] for p in piece]
    ys = [p[1] for piece in obj["hole"] for p in piece]
    w = obj["wall_m"]
    block = [[[min(xs) - w, min(ys) - w], [max(xs) + w, min(ys) - w], [max(xs) + w, max(ys) + w], [min(xs) - w, max(ys) + w]]]
    rec.log(
        "world/hole/block",
        rr.LineStrips3D(outlines(block, 0.0, depth), colors=[[90, 90, 90]], radii=0.0002),
        static=True,
    )
    verts, tris = prism_mesh(obj["peg"], -obj["length_m"], 0.0)
    rec.log(
        "world/tcp/peg",
        rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, albedo_factor=[230, 150, 60, 140]),
        static=True,
    )


def send_series(rr, rec, path, times, values):
    rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=values))


def change_rows(labels):
    """Rows where a label differs from the one before (the first row always)."""
    return [i for i, v in enumerate(labels) if i == 0 or v != labels[i - 1]]


def send_states(rr, rec, path, times_at, rows, states):
    if rows:
        rec.send_columns(path, indexes=times_at(rows), columns=rr.StateChange.columns(state=states))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trace", required=True, help="the per-tick CSV")
    ap.add_argument("--meta", required=True, help="the JSON beside it")
    sink = ap.add_mutually_exclusive_group(required=True)
    sink.add_argument("--out", help="write this .rrd file")
    sink.add_argument("--connect", help="stream to a running viewer at this gRPC URL")
    args = ap.parse_args()
    try:
        import numpy as np
        import rerun as rr
        import rerun.blueprint as rrb
    except ImportError as e:
        fail(f"{sys.executable} cannot import Rerun's SDK ({e}); run src/rerun/setup-rerun-sdk.sh (or .ci/setup)")
    try:
        with open(args.meta) as f:
            meta = json.load(f)
    except (OSError, ValueError) as e:
        fail(f"{args.meta}: {e}")
    cols = read_csv(args.trace)
    n = len(cols["time_s"])
    rows = np.arange(n)
    time_s = cols["time_s"]

    def times_at(idx):
        idx = np.asarray(idx, dtype=np.int64)
        return [rr.TimeColumn("tick", sequence=idx), rr.TimeColumn("time", duration=time_s[idx])]

    times = times_at(rows)
    rec = rr.RecordingStream("tacdiff", recording_id=meta["recording_id"])
    blueprint = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(
                    origin="world",
                    name="peg and hole (nominal hole frame)",
                    # From above and to the side of the hole: z points into the hole.
                    eye_controls=rrb.EyeControls3D(
                        position=[0.07, -0.07, -0.05], look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 0.0, -1.0]
                    ),
                ),
                rrb.StateTimelineView(origin="tree", name="tree"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="plots/policy_vs_filter/fz", name="F_z: policy raw vs filtered [N]"),
                rrb.TimeSeriesView(origin="plots/f_ext", name="external wrench"),
                rrb.TimeSeriesView(origin="plots/depth_m", name="insertion depth [m]"),
                rrb.TextLogView(origin="log", name="log"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )
    if args.out:
        rec.save(args.out, default_blueprint=blueprint)
    else:
        rec.connect_grpc(args.connect, default_blueprint=blueprint)
    rec.send_recording_name(meta["name"])

    log_scene(rr, rec, meta)
    has_pose = all(f"hole_{a}_m" in cols for a in AXES)
    if has_pose:
        pos = np.column_stack([cols[f"hole_{a}_m"] for a in AXES])
        rot = np.column_stack([cols[f"hole_r{a}_rad"] for a in AXES])
        rec.send_columns(
            "world/tcp", indexes=times, columns=rr.Transform3D.columns(translation=pos, quaternion=quaternions(rot))
        )
        rec.log("world/tcp/axes", rr.TransformAxes3D(0.02), static=True)
        step = max(1, n // 2000)
        rec.log("world/tcp_path", rr.LineStrips3D([pos[::step]], colors=[[200, 200, 60]], radii=0.0002), static=True)
    zeros = np.zeros((n, 3))
    arrows = [("f_ext", "f_ext_{}", [220, 60, 60]), ("feed_forward", "ff_f{}", [60, 180, 90])]
    for name, pattern, color in arrows:
        keys = [pattern.format(a) for a in AXES]
        if all(k in cols for k in keys):
            v = np.column_stack([cols[k] for k in keys]) * FORCE_ARROW_M_PER_N
            # Only the colour is static: a static vector would hide the per-tick ones.
            rec.log(f"world/tcp/{name}", rr.Arrows3D.from_fields(colors=[color]), static=True)
            rec.send_columns(f"world/tcp/{name}", indexes=times, columns=rr.Arrows3D.columns(vectors=v, origins=zeros))

    ext = ["f_ext_x", "f_ext_y", "f_ext_z", "tau_ext_x", "tau_ext_y", "tau_ext_z"]
    internal = ["f_in_x", "f_in_y", "f_in_z", "tau_in_x", "tau_in_y", "tau_in_z"]
    twist = ["v_x", "v_y", "v_z", "omega_x", "omega_y", "omega_z"]
    for group, keys in [("f_ext", ext), ("f_in", internal), ("twist", twist)]:
        for k in keys:
            if k in cols:
                send_series(rr, rec, f"plots/{group}/{k}", times, cols[k])
    for c in WRENCH:
        for key, series in [(f"df_{c}", "policy_raw"), (f"ff_{c}", "filtered"), (f"eq_{c}", "equivalent")]:
            if key in cols:
                send_series(rr, rec, f"plots/policy_vs_filter/{c}/{series}", times, cols[key])
        if f"cmd_{c}" in cols:
            send_series(rr, rec, f"plots/commanded/{c}", times, cols[f"cmd_{c}"])
    if "depth_m" in cols:
        send_series(rr, rec, "plots/depth_m", times, cols["depth_m"])
    for c in STIFFNESS:
        unit = "n_per_m" if len(c) == 1 else "nm_per_rad"
        if f"k_{c}_{unit}" in cols:
            send_series(rr, rec, f"plots/stiffness/{c}", times, cols[f"k_{c}_{unit}"])

    for key in TEXT_COLUMNS:
        if key in cols:
            at = change_rows(cols[key])
            send_states(rr, rec, f"tree/{key}", times_at, at, [cols[key][i] for i in at])
    nodes = meta.get("nodes", [])
    by_node = {}
    for s in meta.get("statuses", []):
        if 0 <= s["row"] < n:
            by_node.setdefault(s["node"], []).append(s)
    lines = []
    for node, changes in sorted(by_node.items()):
        label, path = nodes[node] if node < len(nodes) else (f"node {node}", "")
        states = [c["status"] or "idle" for c in changes]
        send_states(rr, rec, f"tree/nodes/n{node:02d}_{entity_part(label)}", times_at, [c["row"] for c in changes], states)
        lines += [(c["row"], f"{label} ({path}): {st}") for c, st in zip(changes, states)]
    if "primitive" in cols:
        for i in change_rows(list(zip(cols["primitive"], cols.get("phase", cols["primitive"])))):
            lines.append((i, f"primitive {cols['primitive'][i]}, phase {cols.get('phase', cols['primitive'])[i]}"))
    lines.sort(key=lambda x: x[0])
    if lines:
        rec.send_columns(
            "log",
            indexes=times_at([r for r, _ in lines]),
            columns=rr.TextLog.columns(text=[t for _, t in lines]),
        )
    summary = meta.get("summary")
    if summary:
        rec.log("summary", rr.TextDocument(summary), static=True)
    rec.flush()
    rec.disconnect()
    where = args.out or args.connect
    print(f"{where}: {n} ticks, {len(meta.get('statuses', []))} node status changes")


if __name__ == "__main__":
    main()
