"""Reads a Rerun recording back with Rerun's own Python SDK, for tests/rerun.rs.

Prints one JSON object: per entity path, its temporal rows as [tick, value] pairs (a scalar, an
arrow's vector, a state or a text; static data under "static"), and, with --parquet FILE
--episode K, that episode's `action` column read with pyarrow beside it.

    .runtime/rerun/venv/bin/python tests/rerun_read.py FILE.rrd [--parquet F --episode K]
"""

import argparse
import json

import pyarrow.parquet as pq
from rerun.experimental import RrdReader

VALUE_COLUMNS = {
    "Scalars:scalars": lambda v: v[0],
    "Arrows3D:vectors": lambda v: v[0],
    "StateChange:state": lambda v: v[0],
    "TextLog:text": lambda v: v[0],
    "Transform3D:translation": lambda v: v[0],
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("rrd")
    ap.add_argument("--parquet")
    ap.add_argument("--episode", type=int)
    args = ap.parse_args()
    reader = RrdReader(args.rrd)
    out = {"recordings": [r.recording_id for r in reader.recordings()], "entities": {}}
    for chunk in reader.stream().collect().stream():
        e = out["entities"].setdefault(chunk.entity_path, {"rows": [], "static": []})
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if chunk.is_static:
            e["static"] += [n for n in names if not n.startswith("rerun.")]
            continue
        ticks = batch.column(names.index("tick")).to_pylist()
        for col, pick in VALUE_COLUMNS.items():
            if col in names:
                values = batch.column(names.index(col)).to_pylist()
                e["rows"] += [[t, pick(v)] for t, v in zip(ticks, values) if v is not None]
    for e in out["entities"].values():
        e["rows"].sort(key=lambda r: r[0])
    if args.parquet:
        table = pq.read_table(args.parquet, filters=[("episode_index", "==", args.episode)])
        out["parquet_action"] = table.column("action").to_pylist()
        out["parquet_frames"] = table.column("frame_index").to_pylist()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
