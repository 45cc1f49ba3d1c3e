#!/usr/bin/env bash
# Recreates the fuzz seed corpora (fuzz/corpus/<target>/, git-ignored) from the real WOMD
# fixtures in ../shared/womd (beside the checkout). Safe to rerun: it only overwrites the seeds
# it writes, so whatever the fuzzer has added to a corpus stays.
#
# Usage: fuzz/seed-corpus.sh [WOMD_DIR]   (default: <repo>/../shared/womd)
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
womd="${1:-${WOMD_DIR:-$here/../../shared/womd}}"
corpus="$here/corpus"

shopt -s nullglob
records=("$womd"/scenario/*.tfrecord)
if [ ${#records[@]} -eq 0 ]; then
    echo "no $womd/scenario/*.tfrecord found; pass the WOMD fixture folder as the argument" >&2
    exit 1
fi

mkdir -p "$corpus/tfrecord_framing" "$corpus/scenario_proto" "$corpus/gpudrive_json"

for f in "${records[@]}"; do
    name="$(basename "$f" .tfrecord)"
    # tfrecord_framing: the whole file.
    cp "$f" "$corpus/tfrecord_framing/$name.tfrecord"
    chmod u+w "$corpus/tfrecord_framing/$name.tfrecord"
    # scenario_proto: the payload of the file's single record, i.e. the file minus its
    # 12-byte header (length + length CRC) and 4-byte footer (data CRC).
    size=$(stat -c %s "$f")
    length=$(od -An -t u8 -N 8 "$f" | tr -d ' ')
    if [ "$length" -ne $((size - 16)) ]; then
        echo "$f holds more than one record (length $length, size $size); skipping its payload" >&2
        continue
    fi
    tail -c +13 "$f" | head -c "$length" > "$corpus/scenario_proto/$name.pb"
done

# gpudrive_json: a tiny valid document written by hand (the real GPUDrive files are 1-4 MB,
# which would make libFuzzer's inferred -max_len huge). 11 steps, the fewest the importer takes
# (WOMD's current step is index 10); one track of each kind of state (valid, invalid flag,
# -10000 marker), and one road of most kinds.
cat > "$corpus/gpudrive_json/tiny.json" <<'JSON'
{"name":"tiny.json","scenario_id":"fuzzseed0001",
"objects":[
{"position":[{"x":0,"y":0,"z":0},{"x":1,"y":0,"z":0},{"x":2,"y":0,"z":0},{"x":3,"y":0,"z":0},{"x":4,"y":0,"z":0},{"x":5,"y":0,"z":0},{"x":6,"y":0,"z":0},{"x":7,"y":0,"z":0},{"x":8,"y":0,"z":0},{"x":9,"y":0,"z":0},{"x":10,"y":0,"z":0}],
"width":2.0,"length":4.5,"height":1.6,
"heading":[0,0,0,0,0,0,0,0,0,0,0.1],
"velocity":[{"x":10,"y":0},{"x":10,"y":0},{"x":10,"y":0},{"x":10,"y":0},{"x":10,"y":0},{"x":10,"y":0},{"x":10,"y":0},{"x":10,"y":0},{"x":10,"y":0},{"x":10,"y":0},{"x":10,"y":0}],
"valid":[true,true,true,true,true,true,true,true,true,true,true],
"goalPosition":{"x":10,"y":0},"type":"vehicle","id":7,"mark_as_expert":false},
{"position":[{"x":-10000,"y":-10000,"z":-10000},{"x":5,"y":3},{"x":5,"y":3},{"x":5,"y":3},{"x":5,"y":3},{"x":5,"y":3},{"x":5,"y":3},{"x":5,"y":3},{"x":5,"y":3},{"x":5,"y":3},{"x":5,"y":3}],
"width":0.6,"length":0.6,"height":1.8,
"heading":[0,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5],
"velocity":[{"x":0,"y":0},{"x":0,"y":1},{"x":0,"y":1},{"x":0,"y":1},{"x":0,"y":1},{"x":0,"y":1},{"x":0,"y":1},{"x":0,"y":1},{"x":0,"y":1},{"x":0,"y":1},{"x":0,"y":1}],
"valid":[false,true,true,true,true,true,true,true,true,true,false],
"goalPosition":{"x":5,"y":3},"type":"pedestrian","id":8,"mark_as_expert":false}
],
"roads":[
{"geometry":[{"x":-5,"y":0,"z":0},{"x":20,"y":0,"z":0}],"type":"lane","map_element_id":2,"id":100},
{"geometry":[{"x":-5,"y":2,"z":0},{"x":20,"y":2,"z":0}],"type":"road_line","map_element_id":6,"id":101},
{"geometry":[{"x":-5,"y":-2},{"x":20,"y":-2}],"type":"road_edge","map_element_id":15,"id":102},
{"geometry":[{"x":20,"y":1,"z":0}],"type":"stop_sign","map_element_id":17,"id":103},
{"geometry":[{"x":12,"y":-2},{"x":14,"y":-2},{"x":14,"y":2},{"x":12,"y":2}],"type":"crosswalk","map_element_id":18,"id":104}
],
"tl_states":{},
"metadata":{"sdc_track_index":0,"objects_of_interest":[7,8],"tracks_to_predict":[{"track_index":1,"difficulty":1}]}}
JSON

for t in tfrecord_framing scenario_proto gpudrive_json; do
    echo "$t: $(ls "$corpus/$t" | wc -l) seed file(s) in $corpus/$t"
done
