#!/usr/bin/env python3
"""Side-by-side LINEMOD benchmark helper for scripts/bench-linemod.sh.

    bench_linemod.py compare --work DIR --ours OURS.jsonl [--threshold 80] [--ts 4,8]
        Runs OpenCV's cv2.linemod on the same templates and frames in a subprocess (the
        `opencv` subcommand below; a crash there is reported, not fatal), then prints both
        sides' timing, their agreement and their hit rates against the frames' truth.jsonl.
    bench_linemod.py opencv --work DIR --out OPENCV.jsonl [--threshold 80] [--ts 4,8]
        The OpenCV side alone: one JSON line per frame, then one summary line.

DIR holds templates/<part>/ (as `hrc-station parts templates` writes them) and frames/
(as `hrc-station assembly render` writes them).

Boxes on both sides are the template mask's bounding box placed in the frame: our JSON's
`box` is that already; OpenCV's match (x, y) is the top-left of its feature bounding box
(addTemplate's bounding_box), which is mapped back to the mask's bounding box here.
"""

import argparse
import glob
import json
import math
import os
import statistics
import subprocess
import sys
import time

PARTS = ("gear", "shaft", "base")
# opencv-contrib-python-headless 5.1.0.95 crashes (SIGSEGV) in Detector.match unless every
# pyramid level's width is a multiple of 16 and each level's size divides by its T; frames
# are padded (black, right and bottom) to multiples of these, which suits T in {4, 5, 8}.
FRAME_MULTIPLE = (160, 80)  # width, height
# Templates go on a black canvas: this margin around the part, sides rounded up to 16.
TEMPLATE_MARGIN = 8


def round_up(v, m):
    return (v + m - 1) // m * m


def load_jsonl(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def frame_files(work):
    return sorted(glob.glob(os.path.join(work, "frames", "frame_*.png")))


# ---------------------------------------------------------------- the OpenCV side


def run_opencv(args):
    import cv2
    import numpy as np

    cv2.setNumThreads(1)
    ts = [int(t) for t in args.ts.split(",")]
    weak, features, strong = (float(v) for v in args.gradient.split(","))
    if ts == [5, 8] and args.gradient == "10,63,55":
        det = cv2.linemod.getDefaultLINE()
    else:
        grad = cv2.linemod.ColorGradient_create(weak, int(features), strong)
        det = cv2.linemod.Detector([grad], ts)
    used_ts = [det.getT(i) for i in range(det.pyramidLevels())]

    # Per part, per template id: (feature box x, y in the canvas, mask box x0, y0, w, h).
    placement = {p: [] for p in PARTS}
    rejected = {p: 0 for p in PARTS}
    counts = {p: 0 for p in PARTS}
    padded_templates = 0
    t0 = time.perf_counter()
    for part in PARTS:
        tdir = os.path.join(args.work, "templates", part)
        for entry in load_jsonl(os.path.join(tdir, "templates.jsonl")):
            counts[part] += 1
            img = cv2.imread(os.path.join(tdir, entry["file"]), cv2.IMREAD_COLOR)
            mask = cv2.imread(os.path.join(tdir, entry["mask"]), cv2.IMREAD_GRAYSCALE)
            h, w = mask.shape
            m = TEMPLATE_MARGIN
            cw, ch = round_up(w + 2 * m, 16), round_up(h + 2 * m, 16)
            if (cw, ch) != (w, h):
                padded_templates += 1
            canvas = np.zeros((ch, cw, 3), np.uint8)
            canvas_mask = np.zeros((ch, cw), np.uint8)
            canvas[m : m + h, m : m + w] = img
            canvas_mask[m : m + h, m : m + w] = mask
            ys, xs = np.nonzero(canvas_mask)
            if len(xs) == 0:
                rejected[part] += 1
                continue
            mx0, my0 = int(xs.min()), int(ys.min())
            mw, mh = int(xs.max()) - mx0 + 1, int(ys.max()) - my0 + 1
            tid, bb = det.addTemplate([canvas], part, canvas_mask)
            if tid < 0:
                rejected[part] += 1
                continue
            assert tid == len(placement[part]), (part, tid)
            placement[part].append((bb[0], bb[1], mx0, my0, mw, mh))
    load_s = time.perf_counter() - t0

    out = open(args.out, "w")
    times = []
    padded_frames = 0
    for path in frame_files(args.work):
        frame = cv2.imread(path, cv2.IMREAD_COLOR)
        h, w = frame.shape[:2]
        pw, ph = round_up(w, FRAME_MULTIPLE[0]), round_up(h, FRAME_MULTIPLE[1])
        if (pw, ph) != (w, h):
            padded_frames += 1
            frame = cv2.copyMakeBorder(frame, 0, ph - h, 0, pw - w, cv2.BORDER_CONSTANT, 0)
        start = time.perf_counter()
        matches, _ = det.match([frame], args.threshold)
        ms = (time.perf_counter() - start) * 1000.0
        times.append(ms)
        best = {}
        for mt in matches:  # sorted best first
            if mt.class_id in best:
                continue
            fx, fy, mx0, my0, mw, mh = placement[mt.class_id][mt.template_id]
            x0, y0 = mt.x - fx + mx0, mt.y - fy + my0
            best[mt.class_id] = {
                "part": mt.class_id,
                "similarity": round(float(mt.similarity), 2),
                "template_id": int(mt.template_id),
                "box": [int(x0), int(y0), int(x0 + mw), int(y0 + mh)],
            }
        out.write(
            json.dumps(
                {
                    "file": os.path.basename(path),
                    "ms": round(ms, 3),
                    "parts": [best[p] for p in PARTS if p in best],
                }
            )
            + "\n"
        )
        out.flush()
    out.write(
        json.dumps(
            {
                "summary": True,
                "opencv": cv2.__version__,
                "ts": used_ts,
                "gradient": [weak, int(features), strong],
                "templates": counts,
                "rejected": rejected,
                "padded_templates": padded_templates,
                "padded_frames": padded_frames,
                "load_s": round(load_s, 2),
                "mean_ms": sum(times) / len(times) if times else None,
            }
        )
        + "\n"
    )
    out.close()


# ---------------------------------------------------------------- the comparison


def iou(a, b):
    ix = max(0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def pct(n, d):
    return f"{100.0 * n / d:5.1f}% ({n}/{d})" if d else "  n/a"


def compare(args):
    work = args.work
    here = os.path.abspath(__file__)
    ocv_out = os.path.join(work, "opencv.jsonl")
    cmd = [sys.executable, here, "opencv", "--work", work, "--out", ocv_out,
           "--threshold", str(args.threshold), "--ts", args.ts, "--gradient", args.gradient]
    proc = subprocess.run(cmd)
    ocv_rows = load_jsonl(ocv_out) if os.path.exists(ocv_out) else []
    summary = next((r for r in ocv_rows if r.get("summary")), None)
    ocv = {r["file"]: r for r in ocv_rows if not r.get("summary")}
    if proc.returncode != 0 or summary is None:
        how = (f"killed by signal {-proc.returncode}" if proc.returncode < 0
               else f"exit code {proc.returncode}")
        print(f"bench-linemod: NOTICE: the OpenCV side failed ({how}) after "
              f"{len(ocv)} frames; the comparison was not completed")
        return 0

    ours = {os.path.basename(r["file"]): r for r in load_jsonl(args.ours)}
    truth = {r["frame"]: r for r in load_jsonl(os.path.join(work, "frames", "truth.jsonl"))}
    files = sorted(truth)
    missing = [f for f in files if f not in ours or f not in ocv]
    if missing:
        print(f"bench-linemod: NOTICE: results missing for {len(missing)} frames: {missing[:3]}")
        files = [f for f in files if f not in missing]

    thr = args.threshold

    def found(row, part):
        for p in row["parts"]:
            if p["part"] == part and p["similarity"] >= thr:
                return p
        return None

    both = agree = only_ours = only_ocv = neither = 0
    dists = []
    hits = {"ours": 0, "opencv": 0, "ours_visible": 0}
    visible = 0
    for f in files:
        for part in PARTS:
            a, b = found(ours[f], part), found(ocv[f], part)
            if a and b:
                both += 1
                d = math.hypot(a["box"][0] - b["box"][0], a["box"][1] - b["box"][1])
                dists.append(d)
                agree += d <= args.agree_px
            elif a:
                only_ours += 1
            elif b:
                only_ocv += 1
            else:
                neither += 1
            t = next((p for p in truth[f]["parts"] if p["part"] == part), None)
            if t and t.get("visible"):
                visible += 1
                for side, m in (("ours", a), ("opencv", b)):
                    if m and iou(m["box"], t["box"]) >= 0.5:
                        hits[side] += 1
                # Ours as the product reports it: its own `visible` flag (ε ≥ 72 by default).
                v = next((p for p in ours[f]["parts"] if p["part"] == part), None)
                if v and v.get("visible") and iou(v["box"], t["box"]) >= 0.5:
                    hits["ours_visible"] += 1

    our_ms = sum(ours[f]["ms"] for f in files) / len(files)
    ocv_ms = sum(ocv[f]["ms"] for f in files) / len(files)
    ratio = ocv_ms / our_ms if our_ms > 0 else float("inf")
    our_med = statistics.median(ours[f]["ms"] for f in files)
    ocv_med = statistics.median(ocv[f]["ms"] for f in files)
    target = args.target
    either = both + only_ours + only_ocv
    templates = summary["templates"]
    rejected = summary["rejected"]

    w = 30
    print()
    print(f"LINEMOD side by side: {len(files)} frames (seed {args.seed}), "
          f"threshold {thr:g}% on both sides, one thread each")
    print(f"{'':{w}} {'hrc-inspect':>16} {'OpenCV ' + summary['opencv']:>18}")
    print(f"{'templates per part':{w}} "
          f"{'/'.join(str(templates[p]) for p in PARTS):>16} "
          f"{'/'.join(str(templates[p] - rejected[p]) for p in PARTS):>18}"
          f"   ({'/'.join(PARTS)})")
    print(f"{'spread T per level':{w}} {args.our_ts:>16} "
          f"{','.join(str(t) for t in summary['ts']):>18}")
    g = summary["gradient"]
    print(f"{'gradient weak/features/strong':{w}} {args.our_gradient:>16} "
          f"{f'{g[0]:g}/{g[1]}/{g[2]:g}':>18}")
    print(f"{'mean detection ms per frame':{w}} {our_ms:>16.1f} {ocv_ms:>18.1f}")
    print(f"{'median detection ms per frame':{w}} {our_med:>16.1f} {ocv_med:>18.1f}")
    print(f"{'hit rate (visible, IoU>=0.5)':{w}} {pct(hits['ours'], visible):>16} "
          f"{pct(hits['opencv'], visible):>18}")
    print(f"{'  ours by its own visible flag':{w}} {pct(hits['ours_visible'], visible):>16}")
    print()
    print(f"speed ratio OpenCV / ours: {ratio:.2f}x  (target >= {target:g}x: "
          f"{'met' if ratio >= target else 'NOT met'}; "
          f"of medians {ocv_med / our_med if our_med > 0 else float('inf'):.2f}x)")
    print("  (both sides are timed on a machine others may share: a busy core moves the ratio)")
    print(f"agreement (both found it, top-lefts within {args.agree_px:g} px): "
          f"{pct(agree, either)} of frame-parts that either side found")
    print(f"  both found {both}, only ours {only_ours}, only OpenCV {only_ocv}, "
          f"neither {neither} (of {len(files) * len(PARTS)} frame-parts)")
    if dists:
        print(f"  mean top-left distance when both found it: {sum(dists) / len(dists):.1f} px "
              f"(max {max(dists):.1f})")
    print(f"frame padding: ours none (any size); OpenCV padded {summary['padded_frames']} of "
          f"{len(files)} frames to multiples of {FRAME_MULTIPLE[0]}x{FRAME_MULTIPLE[1]}, "
          f"{summary['padded_templates']} templates onto black canvases "
          f"(margin {TEMPLATE_MARGIN}, sides multiples of 16)")
    print(f"OpenCV loaded its templates in {summary['load_s']:.1f} s (not timed above)")
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("compare", "opencv"):
        p = sub.add_parser(name)
        p.add_argument("--work", required=True)
        p.add_argument("--threshold", type=float, default=80.0)
        p.add_argument("--ts", default="4,8", help="OpenCV's T per pyramid level")
        p.add_argument("--gradient", default="10,63,55",
                       help="OpenCV ColorGradient weak_threshold,num_features,strong_threshold")
        if name == "opencv":
            p.add_argument("--out", required=True)
        else:
            p.add_argument("--ours", required=True)
            p.add_argument("--seed", default="?")
            p.add_argument("--agree-px", type=float, default=8.0)
            p.add_argument("--target", type=float, default=3.0)
            p.add_argument("--our-ts", default="4,8")
            # hrc_core::parts::detect::DetectorConfig::default(): weak 15, 63 features, strong 45.
            p.add_argument("--our-gradient", default="15/63/45")
    args = ap.parse_args()
    if args.cmd == "opencv":
        run_opencv(args)
        return 0
    return compare(args)


if __name__ == "__main__":
    sys.exit(main())
