#!/usr/bin/env python3
"""Runs the workspace's test binaries side by side, longest first, then prints their times.

`cargo test` runs one test binary after another, and most of ours spend their time in one or
two long tests, so one core idles. This builds them with `cargo test --no-run`, then runs them
(and the doc tests) on as many workers as there are cores, ordered by the durations of the
previous run (kept in $HRC_CACHE/test-times.json), so the longest start first. Each binary
runs in its package's directory, as under `cargo test`, and its output is printed when it
ends (all of it if it failed). Every binary runs even when one fails; the exit status is 1
if any failed.

    scripts/run-tests.py                  # all of them
    scripts/run-tests.py -- --nocapture   # arguments after -- go to every test binary
    HRC_TEST_JOBS=1 scripts/run-tests.py  # one at a time
"""

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CACHE = Path(os.environ.get("HRC_CACHE", Path.home() / ".cache" / "hrc-inspect"))
TIMES = CACHE / "test-times.json"


def test_binaries():
    """(name, executable, package directory) of every test target, built."""
    cmd = ["cargo", "test", "--workspace", "--no-run", "--message-format=json-render-diagnostics"]
    out = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, check=True, text=True).stdout
    found = []
    for line in out.splitlines():
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            continue
        if msg.get("reason") != "compiler-artifact" or not msg.get("executable"):
            continue
        if not msg.get("profile", {}).get("test"):
            continue
        target = msg["target"]
        package = Path(msg["manifest_path"]).parent
        kind = target["kind"][0]
        name = f"{package.name}/{target['name']}" if kind == "test" else f"{package.name} ({kind})"
        found.append((name, [msg["executable"]], package))
    return found


def main():
    args = sys.argv[1:]
    if args[:1] == ["--"]:
        args = args[1:]
    jobs = [(name, exe + args, cwd) for name, exe, cwd in test_binaries()]
    # The doc tests compile as they run; one more job, in the same pool.
    jobs.append(("doc tests", ["cargo", "test", "--workspace", "--doc", "-q"], ROOT))
    try:
        previous = json.loads(TIMES.read_text())
    except (OSError, ValueError):
        previous = {}
    # Longest first; a binary not timed before counts as long, so it is not left for last.
    jobs.sort(key=lambda j: -previous.get(j[0], 120.0))

    workers = int(os.environ.get("HRC_TEST_JOBS", os.cpu_count() or 1))
    lock = threading.Lock()
    results = {}
    queue = list(jobs)

    def worker():
        while True:
            with lock:
                if not queue:
                    return
                name, cmd, cwd = queue.pop(0)
            t0 = time.monotonic()
            with tempfile.TemporaryFile() as log:
                code = subprocess.run(cmd, cwd=cwd, stdout=log, stderr=subprocess.STDOUT).returncode
                log.seek(0)
                text = log.read().decode("utf-8", "replace")
            secs = time.monotonic() - t0
            summary = [l.strip() for l in text.splitlines() if l.startswith("test result:")]
            counts = "; ".join(s.split(". ", 1)[1].split(";")[0] for s in summary if ". " in s)
            with lock:
                results[name] = (code, secs)
                status = "ok" if code == 0 else f"FAILED (exit {code})"
                print(f"== {name}: {status} in {secs:.1f} s ({counts or 'no tests'})", flush=True)
                if code != 0:
                    print(text, flush=True)

    threads = [threading.Thread(target=worker) for _ in range(max(1, workers))]
    t0 = time.monotonic()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.monotonic() - t0

    CACHE.mkdir(parents=True, exist_ok=True)
    TIMES.write_text(json.dumps({n: round(s, 1) for n, (_, s) in results.items()}, indent=1))
    print(f"\n== test binaries, {workers} at a time (longest first by the last run's times)")
    for name, (code, secs) in sorted(results.items(), key=lambda r: -r[1][1]):
        print(f"  {name:<40} {secs:7.1f} s{'' if code == 0 else '  FAILED'}")
    busy = sum(s for _, s in results.values())
    print(f"  {'wall':<40} {wall:7.1f} s (sum of the binaries {busy:.0f} s)")
    failed = [n for n, (c, _) in results.items() if c != 0]
    if failed:
        print(f"FAILED: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
