#!/usr/bin/env python3
"""Python protobuf (upb) decoding the real WOMD fixture records: the reference the womd_io
bench's `decode` is compared with (issue 17: at least 1.7x upb parse-only, same sitting).

Waymo's `scenario.proto` and `map.proto` (and the protos they import, unchanged, under
`protos/`, Apache-2.0) are compiled by grpcio-tools into a temporary folder, then each
record is timed two ways:
  parse      `Scenario.FromString(payload)` alone;
  touch      the parse, then every state's fields and every map point read once (what a
             reader that uses the data pays: upb builds Python objects lazily).
Each is the median of `--repeats` timings of `--loops` calls; throughput is payload bytes over
time, GB/s (1e9 bytes).

    python3 -m venv /tmp/upb && /tmp/upb/bin/pip install -r benches/python/requirements.txt
    /tmp/upb/bin/python benches/python/upb_decode.py [--womd ../shared/womd] [--json out.json]
"""

import argparse
import json
import pathlib
import statistics
import struct
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent
RECORDS = ["motion_data_one_scenario.tfrecord", "womd_scenario_input.tfrecord"]


def compile_protos(out: pathlib.Path):
    """Compiles scenario.proto and map.proto (with their imports) into `out`; returns the module."""
    from grpc_tools import protoc

    protos = HERE / "protos"
    files = [str(p.relative_to(protos)) for p in sorted(protos.rglob("*.proto"))]
    code = protoc.main(["protoc", f"-I{protos}", f"--python_out={out}", *files])
    if code != 0:
        sys.exit(f"protoc failed ({code}) on {files}")
    sys.path.insert(0, str(out))
    from waymo_open_dataset.protos import scenario_pb2  # noqa: E402

    return scenario_pb2


def records(path: pathlib.Path):
    """The payloads of a TFRecord file (framing: u64 length, u32 CRC, data, u32 CRC)."""
    data = path.read_bytes()
    at, out = 0, []
    while at < len(data):
        (length,) = struct.unpack_from("<Q", data, at)
        out.append(data[at + 12 : at + 12 + length])
        at += 12 + length + 4
    return out


def touch(s) -> float:
    """Reads every state's fields and every map point once; returns their sum."""
    total = 0.0
    for track in s.tracks:
        for st in track.states:
            total += st.center_x + st.center_y + st.center_z + st.length + st.width
            total += st.height + st.heading + st.velocity_x + st.velocity_y + st.valid
    for f in s.map_features:
        kind = f.WhichOneof("feature_data")
        if kind is None:
            continue
        data = getattr(f, kind)
        points = getattr(data, "polyline", None) or getattr(data, "polygon", None) or []
        for p in points:
            total += p.x + p.y + p.z
    return total


def timed(fn, loops: int, repeats: int) -> float:
    """Median seconds of one call, over `repeats` timings of `loops` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(loops):
            fn()
        times.append((time.perf_counter() - start) / loops)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--womd", type=pathlib.Path, default=HERE / "../../../shared/womd")
    parser.add_argument("--loops", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--json", type=pathlib.Path, help="also write the numbers here")
    args = parser.parse_args()

    from google.protobuf.internal import api_implementation

    backend = api_implementation.Type()
    with tempfile.TemporaryDirectory() as tmp:
        scenario_pb2 = compile_protos(pathlib.Path(tmp))
        rows = []
        for name in RECORDS:
            (payload,) = records(args.womd / "scenario" / name)
            parsed = scenario_pb2.Scenario.FromString(payload)
            parse_s = timed(lambda: scenario_pb2.Scenario.FromString(payload), args.loops, args.repeats)
            touch_s = timed(
                lambda: touch(scenario_pb2.Scenario.FromString(payload)), args.loops, args.repeats
            )
            rows.append(
                {
                    "record": name,
                    "bytes": len(payload),
                    "tracks": len(parsed.tracks),
                    "map_features": len(parsed.map_features),
                    "parse_us": parse_s * 1e6,
                    "parse_gb_s": len(payload) / parse_s / 1e9,
                    "touch_us": touch_s * 1e6,
                    "touch_gb_s": len(payload) / touch_s / 1e9,
                }
            )
    print(f"python protobuf {backend} backend")
    print(f"{'record':36} {'bytes':>8} {'parse us':>9} {'GB/s':>6} {'touch us':>9} {'GB/s':>6}")
    for r in rows:
        print(
            f"{r['record']:36} {r['bytes']:8d} {r['parse_us']:9.1f} {r['parse_gb_s']:6.3f}"
            f" {r['touch_us']:9.1f} {r['touch_gb_s']:6.3f}"
        )
    if args.json:
        args.json.write_text(json.dumps({"backend": backend, "records": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
