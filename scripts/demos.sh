# Sourced by the assembly scripts: `demo_dir SEED` prints the directory of the synthetic
# demonstration of SEED (video.y4m, truth.jsonl, camera.json), rendering it first when it is
# not in the cache ($HRC_CACHE/demos; about 230 MB and a minute each). Needs $station.
demo_dir() {
    local seed="$1" dir="$HRC_CACHE/demos/s$1"
    if [[ ! -f "$dir/truth.jsonl" || ! -f "$dir/video.y4m" ]]; then
        echo "demos: rendering seed $seed into $dir" >&2
        "$station" assembly render --demo --seed "$seed" --out "$dir" >/dev/null 2>&1 \
            || { echo "demos: rendering seed $seed failed" >&2; return 1; }
    fi
    echo "$dir"
}
