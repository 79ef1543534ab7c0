"""Reads a tacdiff LeRobot v3.0 dataset with pyarrow and pandas and checks it against the values
the Rust side wrote (a JSON file). Usage: check_dataset.py DATASET_DIR EXPECTED.json"""
import json
import sys
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

root = Path(sys.argv[1])
expected = json.loads(Path(sys.argv[2]).read_text())
fails = []


def check(cond, what):
    if not cond:
        fails.append(what)


info = json.loads((root / "meta/info.json").read_text())
check(info["codebase_version"] == "v3.0", "codebase_version")
check(info["fps"] == 1000 and isinstance(info["fps"], int), "fps is int 1000")

data = pq.ParquetFile(root / "data/chunk-000/file-000.parquet")
schema = data.schema_arrow
names = schema.names
want = ["observation.state", "observation.pose", "action", "timestamp", "frame_index", "episode_index", "index",
        "task_index", "episode.success", "primitive", "phase"]
check(names == want, f"columns {names}")
check(schema.field("observation.state").type == pa.list_(pa.float32(), 18), f"state type {schema.field('observation.state').type}")
check(schema.field("observation.pose").type == pa.list_(pa.float32(), 6), f"pose type {schema.field('observation.pose').type}")
check(schema.field("action").type == pa.list_(pa.float32(), 6), f"action type {schema.field('action').type}")
check(schema.field("timestamp").type == pa.float32(), "timestamp float32")
for c in ["frame_index", "episode_index", "index", "task_index"]:
    check(schema.field(c).type == pa.int64(), f"{c} int64")
check(schema.field("episode.success").type == pa.bool_(), "success bool")
check(schema.field("primitive").type == pa.string(), "primitive string")
check(schema.field("phase").type == pa.string(), "phase string")
lengths = expected["lengths"]
check(data.metadata.num_row_groups == len(lengths), f"{data.metadata.num_row_groups} row groups")
for rg in range(data.metadata.num_row_groups):
    check(data.metadata.row_group(rg).num_rows == lengths[rg], f"row group {rg} rows")
    check(data.metadata.row_group(rg).column(0).compression == "SNAPPY", "snappy")

table = data.read()
df = table.to_pandas()
counts = df.groupby("episode_index").size().tolist()
check(counts == lengths, f"rows per episode {counts} vs {lengths}")
check(df["index"].tolist() == list(range(len(df))), "index is 0..N")
for row in expected["rows"]:
    sel = df[(df.episode_index == row["episode"]) & (df.frame_index == row["frame"])]
    check(len(sel) == 1, f"row {row['episode']}/{row['frame']} found once")
    if len(sel) != 1:
        continue
    r = sel.iloc[0]
    check(float(r["timestamp"]) == row["timestamp"], f"timestamp {r['timestamp']} vs {row['timestamp']}")
    check([float(v) for v in r["observation.state"]] == row["state"], f"state of {row['episode']}/{row['frame']}")
    check([float(v) for v in r["action"]] == row["action"], f"action of {row['episode']}/{row['frame']}")
    check([float(v) for v in r["observation.pose"]] == row["pose"], f"pose of {row['episode']}/{row['frame']}")
    check(r["primitive"] == row["primitive"], f"primitive {r['primitive']} vs {row['primitive']}")
    check(r["phase"] == row["phase"], f"phase {r['phase']} vs {row['phase']}")
    check(bool(r["episode.success"]) == row["success"], "success")

tasks = pd.read_parquet(root / "meta/tasks.parquet")
check(tasks.index.name == "task", f"tasks index {tasks.index.name}")
check(list(tasks.index) == [expected["task"]], f"task string {list(tasks.index)}")
check(tasks["task_index"].tolist() == [0], "task_index")

eps = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pandas()
for c in ["episode_index", "tasks", "length", "data/chunk_index", "data/file_index",
          "dataset_from_index", "dataset_to_index", "success", "seed"]:
    check(c in eps.columns, f"episodes column {c}")
check(eps["length"].tolist() == lengths, "episode lengths")
check(eps["seed"].tolist() == expected["seeds"], "seeds")
check([list(t) for t in eps["tasks"]] == [[expected["task"]]] * len(lengths), "tasks lists")
check((eps["dataset_to_index"] - eps["dataset_from_index"]).tolist() == lengths, "from/to")

stats = json.loads((root / "meta/stats.json").read_text())
check(len(stats["observation.state"]["mean"]) == 18, "stats width")
check(len(stats["observation.pose"]["mean"]) == 6, "pose stats width")
check(stats["index"]["count"] == [len(df)], "stats count")
check(abs(stats["action"]["mean"][2] - float(pd.Series([a[2] for a in df["action"]]).mean())) < 1e-4, "action mean")

print(f"pyarrow {pa.__version__}, pandas {pd.__version__}: {len(df)} rows, {len(lengths)} episodes, "
      f"task '{list(tasks.index)[0]}', {len(expected['rows'])} rows compared")
if fails:
    print("FAILED:", *fails, sep="\n  ")
    sys.exit(1)
print("all checks passed")
