#!/usr/bin/env python3
"""Converts MediaPipe's hand_landmark_lite.tflite into the project's `.hrcnn` format and writes
golden outputs of the reference TFLite runtime (ai-edge-litert) for the Rust tests.

Usage: convert_model.py MODEL.tflite OUT.hrcnn GOLDEN.json [--crop IMAGE]

The `.hrcnn` layout is documented in core/src/nn/format.rs (module docs); this script is its
only writer. Weights and biases are copied as the float16 bits the tflite stores (behind its
DEQUANTIZE ops), never re-rounded, so the Rust loader's exact f16 -> f32 conversion gives the
same f32 weights the reference runtime computes with.

Golden inputs are 224x224 RGB u8 images scaled by 1/255 (as f32), so Rust rebuilds them exactly:
  gradient  r = (x + y) * 255 // 446, g = x * 255 // 223, b = y * 255 // 223
  xor       v = ((x ^ y) * 3 + c * 85) & 255            (c = 0, 1, 2 for r, g, b)
  hand      a real hand photo (--crop), resized to 224x224 bilinear; its pixels are embedded
            in the golden file as hex, so the test does not need the photo.
"""

import argparse
import hashlib
import json
import struct
import sys

import numpy as np
import tflite
from ai_edge_litert.interpreter import Interpreter

MAGIC = b"HRCNN\0"
VERSION = 1

# Our op codes (see format.rs).
OP_CONV, OP_DW, OP_ADD, OP_MAXPOOL, OP_MEAN, OP_FC, OP_LOGISTIC = 1, 2, 3, 4, 5, 6, 7
ACT_NONE, ACT_RELU, ACT_RELU6 = 0, 1, 2
DT_F16, DT_F32 = 1, 2

TFL_ACT = {
    tflite.ActivationFunctionType.NONE: ACT_NONE,
    tflite.ActivationFunctionType.RELU: ACT_RELU,
    tflite.ActivationFunctionType.RELU6: ACT_RELU6,
}
BUILTIN_NAMES = {v: k for k, v in tflite.BuiltinOperator.__dict__.items() if not k.startswith("_")}


def fail(msg):
    sys.exit(f"convert_model: {msg}")


class Converter:
    def __init__(self, buf):
        self.buf = buf
        self.m = tflite.Model.GetRootAsModel(buf, 0)
        if self.m.SubgraphsLength() != 1:
            fail(f"expected 1 subgraph, found {self.m.SubgraphsLength()}")
        self.g = self.m.Subgraphs(0)
        self.dequant = {}  # f32 tensor produced by DEQUANTIZE -> its float16 source tensor
        self.act_ids = {}  # tflite activation tensor -> our tensor index
        self.shapes = []  # our tensors: [h, w, c]
        self.layers = []  # encoded layer records
        self.macs = {}

    def opname(self, op):
        oc = self.m.OperatorCodes(op.OpcodeIndex())
        return BUILTIN_NAMES[max(oc.BuiltinCode(), oc.DeprecatedBuiltinCode())]

    def tensor(self, i):
        return self.g.Tensors(i)

    def shape(self, i):
        t = self.tensor(i)
        return [int(d) for d in t.ShapeAsNumpy()] if t.ShapeLength() else []

    def act_tensor(self, i, create=False):
        """Our index of an activation tensor, as [h, w, c] (batch 1)."""
        if i in self.act_ids:
            return self.act_ids[i]
        if not create:
            fail(f"tensor {i} is used before it is produced")
        t = self.tensor(i)
        if t.Type() != tflite.TensorType.FLOAT32:
            fail(f"activation tensor {i} is not float32")
        s = self.shape(i)
        if len(s) == 4 and s[0] == 1:
            hwc = s[1:]
        elif len(s) == 2 and s[0] == 1:
            hwc = [1, 1, s[1]]
        else:
            fail(f"unsupported activation shape {s} of tensor {i}")
        self.act_ids[i] = len(self.shapes)
        self.shapes.append(hwc)
        return self.act_ids[i]

    def blob(self, i, count):
        """Weight or bias tensor i as a Blob: its float16 (or float32) bytes, unchanged."""
        src = self.dequant.get(i, i)
        t = self.tensor(src)
        data = self.m.Buffers(t.Buffer()).DataAsNumpy()
        if isinstance(data, int) or data.size == 0:
            fail(f"constant tensor {src} has no data")
        raw = data.tobytes()
        if t.Type() == tflite.TensorType.FLOAT16:
            dt, size = DT_F16, 2
        elif t.Type() == tflite.TensorType.FLOAT32:
            dt, size = DT_F32, 4
        else:
            fail(f"constant tensor {src} has type {t.Type()}")
        if len(raw) != count * size:
            fail(f"constant tensor {src}: {len(raw)} bytes, expected {count} x {size}")
        return struct.pack("<BI", dt, count) + raw

    @staticmethod
    def same_pads(n, k, s):
        out = (n + s - 1) // s
        total = max((out - 1) * s + k - n, 0)
        return out, total // 2, total - total // 2

    def geometry(self, in_hwc, kh, kw, sh, sw, padding, out_hwc):
        if padding == tflite.Padding.SAME:
            oh, pt, pb = self.same_pads(in_hwc[0], kh, sh)
            ow, pl, pr = self.same_pads(in_hwc[1], kw, sw)
        elif padding == tflite.Padding.VALID:
            oh, pt, pb = (in_hwc[0] - kh) // sh + 1, 0, 0
            ow, pl, pr = (in_hwc[1] - kw) // sw + 1, 0, 0
        else:
            fail(f"padding {padding}")
        if [oh, ow] != out_hwc[:2]:
            fail(f"output {out_hwc} does not match padding arithmetic {oh}x{ow}")
        return struct.pack("<8H", kh, kw, sh, sw, pt, pb, pl, pr)

    def add_layer(self, op, act, inputs, output, tail=b""):
        rec = struct.pack("<BBB", op, act, len(inputs))
        rec += b"".join(struct.pack("<I", i) for i in inputs)
        rec += struct.pack("<I", output) + tail
        self.layers.append(rec)

    def count(self, name, n):
        self.macs[name] = self.macs.get(name, 0) + n

    def convert(self):
        g = self.g
        if g.InputsLength() != 1:
            fail("expected one input")
        self.input = self.act_tensor(int(g.Inputs(0)), create=True)
        for k in range(g.OperatorsLength()):
            op = g.Operators(k)
            name = self.opname(op)
            ins = [int(i) for i in op.InputsAsNumpy()]
            outs = [int(i) for i in op.OutputsAsNumpy()]
            if len(outs) != 1:
                fail(f"op {k} ({name}) has {len(outs)} outputs")
            bo = op.BuiltinOptions()
            if name == "DEQUANTIZE":
                if self.tensor(ins[0]).Type() != tflite.TensorType.FLOAT16:
                    fail(f"DEQUANTIZE {k} of a non-float16 tensor")
                self.dequant[outs[0]] = ins[0]
                continue
            if name in ("CONV_2D", "DEPTHWISE_CONV_2D"):
                o = tflite.Conv2DOptions() if name == "CONV_2D" else tflite.DepthwiseConv2DOptions()
                o.Init(bo.Bytes, bo.Pos)
                if o.DilationHFactor() != 1 or o.DilationWFactor() != 1:
                    fail(f"op {k}: dilation")
                x = self.act_tensor(ins[0])
                y = self.act_tensor(outs[0], create=True)
                ws = self.shape(ins[1])
                if name == "CONV_2D":
                    oc, kh, kw, ic = ws
                    if ic != self.shapes[x][2] or oc != self.shapes[y][2]:
                        fail(f"op {k}: weight shape {ws}")
                    nw = oc * kh * kw * ic
                    opcode = OP_CONV
                    self.count("conv1x1" if kh == kw == 1 else f"conv{kh}x{kw}",
                               self.shapes[y][0] * self.shapes[y][1] * nw)
                else:
                    if o.DepthMultiplier() != 1:
                        fail(f"op {k}: depth multiplier {o.DepthMultiplier()}")
                    one, kh, kw, c = ws
                    if one != 1 or c != self.shapes[x][2] or c != self.shapes[y][2]:
                        fail(f"op {k}: weight shape {ws}")
                    nw = kh * kw * c
                    opcode = OP_DW
                    self.count(f"depthwise{kh}x{kw}", self.shapes[y][0] * self.shapes[y][1] * nw)
                oc_n = self.shapes[y][2]
                geom = self.geometry(self.shapes[x], kh, kw, o.StrideH(), o.StrideW(), o.Padding(),
                                     self.shapes[y])
                if len(ins) < 3 or ins[2] < 0:
                    fail(f"op {k}: no bias")
                tail = geom + self.blob(ins[1], nw) + self.blob(ins[2], oc_n)
                self.add_layer(opcode, TFL_ACT[o.FusedActivationFunction()], [x], y, tail)
            elif name == "ADD":
                o = tflite.AddOptions()
                o.Init(bo.Bytes, bo.Pos)
                a, b = self.act_tensor(ins[0]), self.act_tensor(ins[1])
                y = self.act_tensor(outs[0], create=True)
                if not (self.shapes[a] == self.shapes[b] == self.shapes[y]):
                    fail(f"op {k}: ADD with broadcasting")
                self.add_layer(OP_ADD, TFL_ACT[o.FusedActivationFunction()], [a, b], y)
            elif name == "MAX_POOL_2D":
                o = tflite.Pool2DOptions()
                o.Init(bo.Bytes, bo.Pos)
                x = self.act_tensor(ins[0])
                y = self.act_tensor(outs[0], create=True)
                geom = self.geometry(self.shapes[x], o.FilterHeight(), o.FilterWidth(),
                                     o.StrideH(), o.StrideW(), o.Padding(), self.shapes[y])
                self.add_layer(OP_MAXPOOL, TFL_ACT[o.FusedActivationFunction()], [x], y, geom)
            elif name == "MEAN":
                axes = self.m.Buffers(self.tensor(ins[1]).Buffer()).DataAsNumpy().view("<i4")
                if sorted(int(a) for a in axes) != [1, 2]:
                    fail(f"op {k}: MEAN over axes {list(axes)}")
                x = self.act_tensor(ins[0])
                y = self.act_tensor(outs[0], create=True)
                self.add_layer(OP_MEAN, ACT_NONE, [x], y)
            elif name == "FULLY_CONNECTED":
                o = tflite.FullyConnectedOptions()
                o.Init(bo.Bytes, bo.Pos)
                if o.WeightsFormat() != 0:
                    fail(f"op {k}: weights format {o.WeightsFormat()}")
                x = self.act_tensor(ins[0])
                y = self.act_tensor(outs[0], create=True)
                n_in = int(np.prod(self.shapes[x]))
                n_out = int(np.prod(self.shapes[y]))
                if self.shape(ins[1]) != [n_out, n_in]:
                    fail(f"op {k}: weight shape {self.shape(ins[1])}")
                self.count("fully_connected", n_in * n_out)
                tail = self.blob(ins[1], n_in * n_out) + self.blob(ins[2], n_out)
                self.add_layer(OP_FC, TFL_ACT[o.FusedActivationFunction()], [x], y, tail)
            elif name == "LOGISTIC":
                x = self.act_tensor(ins[0])
                y = self.act_tensor(outs[0], create=True)
                self.add_layer(OP_LOGISTIC, ACT_NONE, [x], y)
            else:
                fail(f"op {k}: unsupported {name}")

        out = bytearray(MAGIC + struct.pack("<H", VERSION))
        out += struct.pack("<I", len(self.shapes))
        for s in self.shapes:
            out += struct.pack("<3I", *s)
        out += struct.pack("<I", self.input)
        out += struct.pack("<I", len(self.layers))
        for rec in self.layers:
            out += rec
        names = []
        for i in range(g.OutputsLength()):
            t = int(g.Outputs(i))
            names.append(self.tensor(t).Name().decode())
            nb = names[-1].encode()
            out += b"" if i else struct.pack("<I", g.OutputsLength())
            out += struct.pack("<H", len(nb)) + nb + struct.pack("<I", self.act_tensor(t))
        return bytes(out), names


def formula_input(kind):
    y, x, c = np.meshgrid(np.arange(224), np.arange(224), np.arange(3), indexing="ij")
    if kind == "gradient":
        v = np.where(c == 0, (x + y) * 255 // 446, np.where(c == 1, x * 255 // 223, y * 255 // 223))
    elif kind == "xor":
        v = ((x ^ y) * 3 + c * 85) & 255
    else:
        raise ValueError(kind)
    return v.astype(np.uint8)


def crop_input(path):
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB").resize((224, 224), Image.BILINEAR), dtype=np.uint8)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("tflite")
    ap.add_argument("hrcnn")
    ap.add_argument("golden")
    ap.add_argument("--crop", help="a hand photo for the third golden case")
    args = ap.parse_args()

    buf = open(args.tflite, "rb").read()
    conv = Converter(buf)
    data, names = conv.convert()
    with open(args.hrcnn, "wb") as f:
        f.write(data)
    total = sum(conv.macs.values())
    print(f"convert_model: {len(conv.layers)} layers, {len(conv.shapes)} tensors, "
          f"{len(data)} bytes, {total / 1e6:.1f} M multiply-adds:")
    for k, v in sorted(conv.macs.items(), key=lambda kv: -kv[1]):
        print(f"  {k:16} {v / 1e6:7.2f} M")

    interp = Interpreter(model_path=args.tflite)
    interp.allocate_tensors()
    inp = interp.get_input_details()[0]
    outs = {d["name"]: d["index"] for d in interp.get_output_details()}
    cases = [("gradient", formula_input("gradient"), {"formula": "gradient"}),
             ("xor", formula_input("xor"), {"formula": "xor"})]
    if args.crop:
        try:
            import PIL  # noqa: F401  (only the photo case needs Pillow)
        except ImportError:
            print("convert_model: NOTICE Pillow missing; skipping the photo case")
            args.crop = None
    if args.crop:
        px = crop_input(args.crop)
        cases.append(("hand", px, {"rgb8_hex": px.tobytes().hex(),
                                   "source": args.crop.split("/data/")[-1]
                                   + " resized to 224x224 (PIL bilinear)"}))
    else:
        print("convert_model: NOTICE no --crop photo; golden file has the formula cases only")
    golden = {
        "comment": "Reference outputs of ai-edge-litert on hand_landmark_lite.tflite; "
                   "written by scripts/convert_model.py. Inputs are u8 RGB / 255 as f32.",
        "tflite_sha256": hashlib.sha256(buf).hexdigest(),
        "hrcnn_sha256": hashlib.sha256(data).hexdigest(),
        "cases": [],
    }
    for name, px, spec in cases:
        x = (px.astype(np.float32) / np.float32(255.0)).reshape(1, 224, 224, 3)
        interp.set_tensor(inp["index"], x)
        interp.invoke()
        res = {n: [float(v) for v in interp.get_tensor(outs[n]).reshape(-1)] for n in names}
        golden["cases"].append({"name": name, "input": spec, "outputs": res})
        print(f"convert_model: golden case {name}: presence {res['Identity_1'][0]:.4f}")
    with open(args.golden, "w") as f:
        json.dump(golden, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
