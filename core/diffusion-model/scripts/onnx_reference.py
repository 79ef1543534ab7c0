#!/usr/bin/env python3
"""Runs the authors' released ONNX graphs with onnxruntime for cross-checks of the native sampler.

For each model it writes to a JSON file:
  - cases: observation, the noise fed to the graph, and its output. The graph's RandomNormalLike
    nodes are replaced by inputs (node k in graph order -> noise values 6k..6k+5: the initial y,
    then z of each step with i > 1), so the native sampler can be fed the same noise;
  - dist: mean and standard deviation of the unmodified graph's output (its own in-graph noise)
    over many samples of one observation;
  - ort_latency: single-thread batch-1 latency of the unmodified graph (median, p10, p90 in s).
Usage: onnx_reference.py MODEL_DIR OUT.json [--samples 20000] [--cases 6]
"""
import argparse, json, time
import numpy as np
import onnx
import onnxruntime as ort

SCALE = [5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 0.01, 0.01, 0.01, 0.05, 0.05, 0.05]


def observation(k):
    # Same formula as tacdiff_policy_native::bench::sample_observation.
    return np.array([np.float32(np.sin(np.float32((i * 7 + k * 13) * 0.61))) * SCALE[i % 18] for i in range(36)],
                    dtype=np.float32)


def noise_inputs(model):
    g = model.graph
    rn = [n for n in g.node if n.op_type == "RandomNormalLike"]
    for k, n in enumerate(rn):
        name = f"noise_{k}"
        n.op_type = "Identity"
        del n.attribute[:]
        del n.input[:]
        n.input.append(name)
        g.input.append(onnx.helper.make_tensor_value_info(name, onnx.TensorProto.FLOAT, ["batch_size", 6]))
    return len(rn)


def session(model_bytes):
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    return ort.InferenceSession(model_bytes, so, providers=["CPUExecutionProvider"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model_dir")
    ap.add_argument("out")
    ap.add_argument("--samples", type=int, default=20000)
    ap.add_argument("--cases", type=int, default=6)
    ap.add_argument("--latency-calls", type=int, default=300)
    a = ap.parse_args()
    rng = np.random.default_rng(1234)
    out = {"onnxruntime": ort.__version__, "models": []}
    for n in [128, 256, 512]:
        path = f"{a.model_dir}/TacDiffusion_model_{n}.onnx"
        m = onnx.load(path)
        plain = session(m.SerializeToString())
        k = noise_inputs(m)
        fed = session(m.SerializeToString())
        cases = []
        for c in range(a.cases):
            obs = observation(c)[None, :]
            noise = rng.standard_normal((k, 1, 6)).astype(np.float32)
            feeds = {"input": obs, **{f"noise_{j}": noise[j] for j in range(k)}}
            y = fed.run(None, feeds)[0][0]
            cases.append({"obs": obs[0].tolist(), "noise": noise.reshape(-1).tolist(), "output": y.tolist()})
        obs0 = np.repeat(observation(0)[None, :], a.samples, axis=0)
        ys = plain.run(None, {"input": obs0})[0].astype(np.float64)
        one = observation(0)[None, :]
        for _ in range(20):
            plain.run(None, {"input": one})
        lat = []
        for _ in range(a.latency_calls):
            t = time.perf_counter()
            plain.run(None, {"input": one})
            lat.append(time.perf_counter() - t)
        lat = np.sort(np.array(lat))
        out["models"].append({
            "hidden": n, "path": path, "noise_nodes": k, "cases": cases,
            "dist": {"obs_case": 0, "samples": a.samples, "mean": ys.mean(0).tolist(), "std": ys.std(0).tolist()},
            "ort_latency": {"median": float(np.median(lat)), "p10": float(lat[len(lat) // 10]),
                            "p90": float(lat[len(lat) * 9 // 10])},
        })
        print(f"N = {n}: {k} noise nodes, ORT 1-thread batch-1 median {np.median(lat) * 1e3:.2f} ms", flush=True)
    with open(a.out, "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
