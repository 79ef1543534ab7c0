"""How much of the equivalent action a_eq do a policy's inputs explain? Linear least squares of
a_eq (`action.equivalent`) on several input sets, fitted on the post-contact ticks of the first
TRAIN successful episodes of a tacdiff dataset (schema 3: `observation.pose`) and scored on the
next TEST ones: held-out R^2 and rms residual per axis (doc/imitation.md has the figures).

Usage: fit_equivalent_action.py DATASET [TRAIN [TEST]]   (defaults 60, 20)
Needs numpy and pyarrow (the project venv: .runtime/py/venv/bin/python)."""
import os
import sys

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq

root = sys.argv[1]
n_train = int(sys.argv[2]) if len(sys.argv) > 2 else 60
n_test = int(sys.argv[3]) if len(sys.argv) > 3 else 20
LAG = 6  # the previous observation is 6 ticks back
COLS = ["observation.state", "observation.pose", "action.equivalent", "episode_index", "primitive", "phase",
        "episode.success"]

files = sorted(os.path.join(d, f) for d, _, fs in os.walk(os.path.join(root, "data")) for f in fs
               if f.endswith(".parquet"))
episodes = []
for path in files:
    t = pq.read_table(path, columns=COLS)
    for e in np.unique(t["episode_index"].to_numpy()):
        s = t.filter(pc.equal(t["episode_index"], e))
        if not s["episode.success"][0].as_py():
            continue
        prim = np.array(s["primitive"].to_pylist())
        k = np.nonzero(~np.isin(prim, ["approach", "contact"]))[0]
        k = k[k >= LAG]
        if len(k) == 0:
            continue
        obs = np.array(s["observation.state"].to_pylist(), dtype=np.float64)
        pose = np.array(s["observation.pose"].to_pylist(), dtype=np.float64)
        a = np.array(s["action.equivalent"].to_pylist(), dtype=np.float64)
        clock = (k - k[0]) / 1000.0
        episodes.append((obs[k], obs[k - LAG], pose[k], pose[k - LAG], a[k], clock, np.array(s["phase"].to_pylist())[k]))
        if len(episodes) >= n_train + n_test:
            break
    if len(episodes) >= n_train + n_test:
        break
if len(episodes) < n_train + n_test:
    sys.exit(f"{root}: {len(episodes)} successful episodes, {n_train} + {n_test} needed")

NO_F_IN = [i for i in range(18) if not 6 <= i < 12]
PHASES = ["tilt", "drop", "slide", "stand", "wiggle", "push"]


def features(ep, f_in, pose, time):
    o, op, p, pp, _, clock, phase = ep
    x = np.hstack([o if f_in else o[:, NO_F_IN], op if f_in else op[:, NO_F_IN]] + ([p, pp] if pose else []))
    cols = [x, np.ones((len(x), 1))]
    if time:
        # The clock as 0.1 s steps, and every input per sub-phase of the expert.
        cols.append((clock[:, None] >= np.arange(0, 12.0, 0.1)[None, :]).astype(float))
        onehot = np.stack([(phase == n).astype(float) for n in PHASES], 1)
        cols.append((onehot[:, :, None] * x[:, None, :]).reshape(len(x), -1))
    return np.hstack(cols)


train, test = episodes[:n_train], episodes[n_train:]
print(f"{n_train} train / {n_test} test episodes, {sum(len(e[0]) for e in train)} / "
      f"{sum(len(e[0]) for e in test)} ticks")
names = ["fx", "fy", "fz", "tx", "ty", "tz"]
for label, f_in, pose, time in [("paper's 36", 1, 0, 0), ("no f_in", 0, 0, 0), ("36 + pose", 1, 1, 0),
                                ("no f_in + pose", 0, 1, 0), ("36 + time/phase", 1, 0, 1),
                                ("no f_in + pose + time/phase", 0, 1, 1)]:
    X = np.vstack([features(e, f_in, pose, time) for e in train])
    Y = np.vstack([e[4] for e in train])
    Xt = np.vstack([features(e, f_in, pose, time) for e in test])
    Yt = np.vstack([e[4] for e in test])
    W, *_ = np.linalg.lstsq(X, Y, rcond=None)
    res = Yt - Xt @ W
    r2 = 1 - res.var(0) / np.maximum(Yt.var(0), 1e-12)
    rms = np.sqrt((res ** 2).mean(0))
    print(f"{label:>28}: R^2 " + " ".join(f"{n} {v:5.2f}" for n, v in zip(names, r2))
          + "  rms " + " ".join(f"{v:.2f}" for v in rms))
