#!/usr/bin/env python3
"""Runs an ONNX graph exported by tacdiff (tacdiff_diffusion_model::export) with onnxruntime.

Usage: onnx_run.py MODEL.onnx IN.json OUT.json
IN.json:  {"cases": [{"NAME": {"shape": [...], "data": [...]}, ...}, ...]}  (float32 inputs)
OUT.json: {"onnxruntime": version, "opset": [...], "nodes": n,
           "outputs": [[...], ...]               (default graph optimisations, 1 thread),
           "outputs_unoptimised": [[...], ...]}  (ORT_DISABLE_ALL)
The model is first checked with onnx.checker (full check, with shape inference).
"""
import json
import sys

import numpy as np
import onnx
import onnxruntime as ort


def session(path, level):
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    so.graph_optimization_level = level
    return ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])


def main():
    model_path, in_path, out_path = sys.argv[1:4]
    m = onnx.load(model_path)
    onnx.checker.check_model(m, full_check=True)
    with open(in_path) as f:
        cases = json.load(f)["cases"]
    out = {
        "onnxruntime": ort.__version__,
        "opset": [[o.domain, o.version] for o in m.opset_import],
        "nodes": len(m.graph.node),
    }
    for key, level in [("outputs", ort.GraphOptimizationLevel.ORT_ENABLE_ALL),
                       ("outputs_unoptimised", ort.GraphOptimizationLevel.ORT_DISABLE_ALL)]:
        s = session(model_path, level)
        res = []
        for c in cases:
            feeds = {k: np.asarray(v["data"], dtype=np.float32).reshape(v["shape"]) for k, v in c.items()}
            y = s.run(None, feeds)[0]
            res.append([float(v) for v in y.reshape(-1)])
        out[key] = res
    with open(out_path, "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
