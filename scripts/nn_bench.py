#!/usr/bin/env python3
"""Times one forward pass of a .tflite model with the reference runtime (ai-edge-litert,
XNNPACK, one thread) on the fixed input `hrc-station nn-bench` uses: value i of the NHWC
tensor is (i*37 mod 251) / 250. Prints one JSON object like `hrc-station nn-bench --json`."""
import argparse
import json
import time

import numpy as np
from ai_edge_litert.interpreter import Interpreter


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("model")
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    it = Interpreter(model_path=a.model, num_threads=a.threads)
    it.allocate_tensors()
    inp = it.get_input_details()[0]
    n = int(np.prod(inp["shape"]))
    x = ((np.arange(n, dtype=np.int64) * 37 % 251).astype(np.float32) / 250.0).reshape(
        inp["shape"]
    )
    it.set_tensor(inp["index"], x)
    for _ in range(2):
        it.invoke()
    times = []
    for _ in range(a.runs):
        t = time.perf_counter()
        it.invoke()
        times.append((time.perf_counter() - t) * 1e3)
    print(
        json.dumps(
            {
                "model": a.model,
                "ms_per_run": sum(times) / len(times),
                "ms_min": min(times),
                "runs": a.runs,
                "runtime": "ai-edge-litert",
                "threads": a.threads,
            }
        )
    )


if __name__ == "__main__":
    main()
