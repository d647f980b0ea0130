#!/usr/bin/env bash
# The figures of docs/performance.md's "The dataset site at scale": `mapit
# site` over datasets grown from the test data to each size given, run
# fresh and then again over the unchanged dataset, with the ratios between
# the largest and the smallest size from the same run.
#
#   scripts/site-scale.sh [PAIRS...]                  (default: 20000 200000)
#
#   PLACE_PAIRS  pairs per place (default 10000; a size below it is one place)
#   MODE         link (the site inside the dataset, --link-dataset; default)
#                or copy (a site published alone)
#   MASKS        npy (what mapit writes; default) or npz (the seed's masks
#                rewritten by numpy's savez_compressed, as MIA's BEV stage
#                stores them)
#   PROFILE      release (default) or debug
#   MAPIT        a mapit binary to use instead of building one
#
# The seed is what `mapit curate` makes against the local stand-in of
# every service (8 pairs: 512 × 384 photos, masks, dump.json, the metadata
# table, splits.json). Each size is grown from it by hard links under new
# ids (dump.json, the metadata table and splits.json rewritten with them,
# positions spread over the place), so it costs directory entries, not
# bytes. Printed per size: CPU (user + sys) and wall time per pair, peak
# memory, bytes and files the site holds per pair, the second run's time,
# and a third run's under a new title (every page made again, the places'
# statistics and pictures kept); then largest/smallest of each (1.00 for a
# per-pair figure is linear; memory is per place, so it should stay flat).
set -euo pipefail
cd "$(dirname "$0")/.."
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(20000 200000)
place_pairs=${PLACE_PAIRS:-10000}
mode=${MODE:-link}
masks=${MASKS:-npy}
profile=${PROFILE:-release}
if [ -z "${MAPIT:-}" ]; then
  flag=$([ "$profile" = release ] && echo --release || echo)
  cargo build --locked $flag -p mapit-cli --features fixtures --quiet
  MAPIT="${CARGO_TARGET_DIR:-target}/$([ "$profile" = release ] && echo release || echo debug)/mapit"
fi
work=$(mktemp -d "${TMPDIR:-/tmp}/mapit-site-scale.XXXXXX")
standin=
trap '[ -n "$standin" ] && kill "$standin" 2>/dev/null; rm -rf "$work"' EXIT

# The seed: a curated place from the stand-in.
"$MAPIT" fixtures serve --dir tests/fixtures --port 0 --curate-config "$work/c.toml" >"$work/standin.log" 2>&1 &
standin=$!
for _ in $(seq 300); do grep -q "curate config in" "$work/standin.log" && break; sleep 0.1; done
cat >>"$work/c.toml" <<CONF
[limits]
rates = { nominatim = 1000.0, tiles = 1000.0, graph = 1000.0, cdn = 1000.0, overpass = 1000.0 }
CONF
MAPILLARY_TOKEN="MLY|4242424242|siteScaleToken0123456789abcdef0" \
  "$MAPIT" curate --config "$work/c.toml" --out "$work/seed" -q >"$work/curate.log" 2>&1
kill "$standin" 2>/dev/null || true
standin=
if [ "$masks" = npz ]; then
  python3 - "$work/seed" <<'PY'
import glob, os, sys
import numpy as np
for f in glob.glob(os.path.join(sys.argv[1], "*", "*", "*.npy")):
    if os.path.basename(os.path.dirname(f)) in ("semantic_masks", "flood_fill"):
        np.savez_compressed(f[:-4] + ".npz", np.load(f))
        os.remove(f)
PY
fi

grow() { # pairs, dir
  python3 - "$work/seed" "$1" "$2" "$place_pairs" "$masks" <<'PY'
import json, os, sys
import pyarrow as pa, pyarrow.parquet as pq
seed, pairs, out, per_place, ext = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4]), sys.argv[5]
samples, metas = [], {}
for place in sorted(os.listdir(seed)):
    d = os.path.join(seed, place)
    if not os.path.isfile(os.path.join(d, "dump.json")):
        continue
    t = pq.read_table(os.path.join(d, "image_metadata_filtered_processed.parquet"))
    for row in t.to_pylist():
        metas[row["id"]] = row
    for seq in json.load(open(os.path.join(d, "dump.json"))).values():
        for key, view in seq["views"].items():
            i = key[: -len("_undistorted")]
            samples.append((d, i, view, seq["cameras"][view["camera_id"]]))
samples.sort(key=lambda s: s[1])
schema = pq.read_schema(os.path.join(samples[0][0], "image_metadata_filtered_processed.parquet"))
splits = {"train": {}, "val": {}, "test": {}}
n_places = max(1, -(-pairs // per_place))
made = 0
for p in range(n_places):
    name = f"city_{p:03d}"
    d = os.path.join(out, name)
    for sub in ("images", "semantic_masks", "flood_fill"):
        os.makedirs(os.path.join(d, sub))
    n = min(per_place, pairs - made)
    seqs, rows = {}, []
    for j in range(n):
        src, sid, view, cam = samples[j % len(samples)]
        new = str(9_000_000_000_000_000 + made + j)
        key = f"{new}_undistorted"
        os.link(os.path.join(src, "images", f"{sid}_undistorted.jpg"), os.path.join(d, "images", key + ".jpg"))
        for sub in ("semantic_masks", "flood_fill"):
            os.link(os.path.join(src, sub, f"{sid}.{ext}"), os.path.join(d, sub, f"{new}.{ext}"))
        # Sequences of 100 images, 5 m apart; sequences 40 m apart: a
        # place of 10,000 pairs covers about 0.5 km by 4 km.
        lat, lon = view["latlong"]
        seq_no, k = divmod(j, 100)
        v = dict(view, camera_id=key, latlong=[lat + seq_no * 3.6e-4 + p * 0.05, lon + k * 5.8e-5],
                 capture_time=view["capture_time"] + j * 2000)
        s = seqs.setdefault(f"seq{p:03d}_{seq_no:05d}", {"views": {}, "cameras": {}})
        s["views"][key] = v
        s["cameras"][key] = dict(cam, id=key)
        rows.append(dict(metas[sid], id=new))
        stage = "train" if j % 10 < 8 else ("val" if j % 10 == 8 else "test")
        splits[stage].setdefault(name, []).append(int(new))
    json.dump(seqs, open(os.path.join(d, "dump.json"), "w"))
    pq.write_table(pa.Table.from_pylist(rows, schema=schema), os.path.join(d, "image_metadata_filtered_processed.parquet"))
    json.dump({"pairs": n}, open(os.path.join(d, "yields.json"), "w"))
    made += n
json.dump(splits, open(os.path.join(out, "splits.json"), "w"))
PY
}

run() { # label, dataset, site, more arguments
  local label=$1 data=$2 site=$3 extra=()
  shift 3
  [ "$mode" = link ] && extra=(--link-dataset)
  /usr/bin/time -f "%e %U %S %M" -o "$work/$label.time" \
    "$MAPIT" site "$data" -o "$site" --no-tiles "${extra[@]}" "$@" >"$work/$label.out" 2>"$work/$label.err" || {
    echo "mapit site failed ($label):" >&2
    tail -5 "$work/$label.err" >&2
    exit 1
  }
}

for n in "${sizes[@]}"; do
  data="$work/data-$n"
  mkdir -p "$data"
  grow "$n" "$data"
  site=$([ "$mode" = link ] && echo "$data/site" || echo "$work/site-$n")
  sync
  run "first-$n" "$data" "$site"
  run "second-$n" "$data" "$site"
  run "retitled-$n" "$data" "$site" --title "Renamed"
  python3 - "$site" "$n" >"$work/size-$n" <<'PY'
import os, sys
site, n = sys.argv[1], int(sys.argv[2])
files = size = 0
for root, _, names in os.walk(site):
    for f in names:
        files += 1
        size += os.path.getsize(os.path.join(root, f))
print(files, size)
PY
  grep "^site of" "$work/second-$n.err" >"$work/second-$n.line" || true
  grep "^site of" "$work/retitled-$n.err" >"$work/retitled-$n.line" || true
  rm -rf "$site" "$data"
done

python3 - "$work" "$mode" "$masks" "$place_pairs" "$MAPIT" "${sizes[@]}" <<'PY'
import os, sys
work, mode, masks, per_place, mapit = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5]
sizes = [int(x) for x in sys.argv[6:]]
def t(label):
    e, u, s, m = open(f"{work}/{label}.time").read().split()[-4:]
    return float(e), float(u) + float(s), int(m)
flags = sorted({f for line in open("/proc/cpuinfo") if line.startswith("flags") for f in line.split()[2:]}
               & {"sse4_2", "avx", "avx2", "fma", "bmi2", "avx512f", "avx512bw", "avx512vl"})
print(f"mapit site ({mode} mode, .{masks} masks), {os.cpu_count()} cores ({' '.join(flags)}), {per_place} pairs a place, load {os.getloadavg()[0]:.1f}:")
rows = {}
for n in sizes:
    wall, cpu, rss = t(f"first-{n}")
    wall2, cpu2, _ = t(f"second-{n}")
    wall3, cpu3, _ = t(f"retitled-{n}")
    files, size = map(int, open(f"{work}/size-{n}").read().split())
    rows[n] = (cpu / n * 1e3, wall / n * 1e3, rss / 1024, size / n / 1024, files / n, wall2, cpu2)
    print(f"  {n:>7} pairs: CPU {rows[n][0]:.2f} ms/pair, wall {rows[n][1]:.2f} ms/pair ({wall:.0f} s), peak memory {rows[n][2]:.0f} MiB, "
          f"{rows[n][3]:.1f} KiB and {rows[n][4]:.2f} files a pair; second run {wall2:.2f} s wall, {cpu2:.2f} s CPU")
    print(f"           second run: {open(f'{work}/second-{n}.line').read().strip()}")
    print(f"           under a new title: CPU {cpu3 / n * 1e3:.2f} ms/pair, wall {wall3:.1f} s: {open(f'{work}/retitled-{n}.line').read().strip()}")
if len(sizes) > 1:
    a, b = sizes[0], sizes[-1]
    names = ["CPU/pair", "wall/pair", "peak memory", "bytes/pair", "files/pair", "second run wall"]
    ratio = lambda i: f"{rows[b][i] / rows[a][i]:.2f}" if rows[a][i] else "n/a"
    print(f"  {b}/{a}: " + ", ".join(f"{k} {ratio(i)}" for i, k in enumerate(names)))
PY
