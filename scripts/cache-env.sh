# Sourced by the scripts: where compiled code and fetched tools are kept between runs.
# Everything goes under one per-user cache outside the clone, so the working tree and every
# clean clone on this machine share compiled dependencies and fetched models; a caller's own
# CARGO_TARGET_DIR (or HRC_CACHE) wins. Deleting the folder only costs a rebuild.
HRC_CACHE="${HRC_CACHE:-${XDG_CACHE_HOME:-${HOME:-/tmp}/.cache}/hrc-inspect}"
export HRC_CACHE
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HRC_CACHE/target}"
mkdir -p "$HRC_CACHE" "$CARGO_TARGET_DIR"
