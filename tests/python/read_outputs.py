#!/usr/bin/env python3
"""Independent reader of a `paboc run` output directory.

Reads metrics.csv, trajectory.csv and (microgrid runs) secondary.csv with
the standard csv module and run.mcap with the `mcap` package
(tests/python/requirements.txt; its zstd-compressed chunks need the
`zstandard` package), and checks that they agree: same channels, same number
of rows, same times and values, times strictly increasing, and t_reached of
summary.json equal to the last row's time. It also checks what makes the
files self-describing: the MCAP chunks are compressed, the `paboc.run`
metadata record equals summary.json's `meta` block, the `scenario.toml`
attachment and the scenario.toml file both hash to meta.scenario_sha256
(hashlib), every schema field has a unit equal to summary.json's
`units.columns`. Prints one line per file; exits 1 on any mismatch, 3 if a
package is missing (so a caller can tell "cannot check" from "wrong").

Usage: python3 tests/python/read_outputs.py OUT_DIR
"""
import csv
import hashlib
import json
import math
import os
import sys


def fail(msg):
    print(f"read_outputs: FAIL: {msg}")
    sys.exit(1)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        fail(f"{path}: empty")
    header, body = rows[0], rows[1:]
    if header[0] != "t":
        fail(f"{path}: first column is {header[0]!r}, not 't'")
    data = []
    for k, r in enumerate(body):
        if len(r) != len(header):
            fail(f"{path}: row {k + 2} has {len(r)} fields, header has {len(header)}")
        data.append([float(v) if v not in ("", "nan", "NaN") else math.nan for v in r])
    for a, b in zip(data, data[1:]):
        if not b[0] > a[0]:
            fail(f"{path}: times not increasing at t = {b[0]}")
    return header, data


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        sys.exit(2)
    out = sys.argv[1]
    try:
        from mcap.reader import make_reader
        import zstandard  # noqa: F401  (the reader decompresses zstd chunks with it)
    except ImportError as e:
        print(f"read_outputs: SKIP: python package missing: {e}")
        sys.exit(3)
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    csvs = {}
    for name in ("metrics", "trajectory", "secondary"):
        path = os.path.join(out, f"{name}.csv")
        if os.path.exists(path):
            csvs[name] = read_csv(path)
            print(f"{name}.csv: {len(csvs[name][1])} rows x {len(csvs[name][0])} columns")
    if "metrics" not in csvs:
        fail("metrics.csv missing")
    msgs = {}
    meta = summary.get("meta")
    if meta is None:
        fail("summary.json has no meta block")
    units = summary.get("units", {}).get("columns", {})
    with open(os.path.join(out, "run.mcap"), "rb") as f:
        reader = make_reader(f)
        info = reader.get_summary()
        comps = {c.compression for c in info.chunk_indexes}
        if not comps or "" in comps:
            fail(f"run.mcap: uncompressed chunks ({comps})")
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "json":
                fail(f"channel {channel.topic}: encoding {channel.message_encoding}")
            msgs.setdefault(channel.topic.lstrip("/"), []).append(
                (message.log_time, json.loads(message.data))
            )
        for sch in info.schemas.values():
            props = json.loads(sch.data)["properties"]
            name = sch.name.removeprefix("paboc.")
            for col, field in props.items():
                want = units.get(name, {}).get(col)
                if field.get("unit") != want:
                    fail(f"schema {sch.name}: {col} unit {field.get('unit')!r}, summary {want!r}")
        records = [m for m in reader.iter_metadata() if m.name == "paboc.run"]
        if len(records) != 1:
            fail(f"run.mcap: {len(records)} paboc.run metadata records")
        rec = records[0].metadata
        for key in ("paboc_version", "scenario_path", "scenario_sha256"):
            if rec.get(key) != meta[key]:
                fail(f"metadata {key}: {rec.get(key)!r} vs summary {meta[key]!r}")
        if json.loads(rec["command_line"]) != meta["command_line"]:
            fail("metadata command_line differs from summary.json")
        atts = [a for a in reader.iter_attachments() if a.name == "scenario.toml"]
        if len(atts) != 1:
            fail(f"run.mcap: {len(atts)} scenario.toml attachments")
        if hashlib.sha256(atts[0].data).hexdigest() != meta["scenario_sha256"]:
            fail("scenario.toml attachment does not hash to meta.scenario_sha256")
    with open(os.path.join(out, "scenario.toml"), "rb") as f:
        if hashlib.sha256(f.read()).hexdigest() != meta["scenario_sha256"]:
            fail("scenario.toml does not hash to meta.scenario_sha256")
    print(f"run.mcap: chunks {sorted(comps)}, metadata paboc.run, scenario attachment ok")
    print("run.mcap: " + ", ".join(f"/{k}: {len(v)} messages" for k, v in sorted(msgs.items())))
    for name, (header, data) in csvs.items():
        m = msgs.get(name)
        if m is None:
            fail(f"run.mcap has no channel /{name}")
        if len(m) != len(data):
            fail(f"/{name}: {len(m)} messages, {name}.csv has {len(data)} rows")
        for (log_time, obj), row in zip(m, data):
            if abs(log_time - round(row[0] * 1e9)) > 1:
                fail(f"/{name}: log time {log_time} ns vs csv t = {row[0]}")
            for col, v in zip(header, row):
                w = obj.get(col)
                if w is None and math.isnan(v):
                    continue
                if w is None or not math.isclose(float(w), v, rel_tol=1e-12, abs_tol=1e-300):
                    fail(f"/{name}: column {col} at t = {row[0]}: mcap {w} vs csv {v}")
    last = csvs["metrics"][1][-1][0]
    if not math.isclose(summary["t_reached"], last, rel_tol=1e-12, abs_tol=1e-12):
        fail(f"summary t_reached {summary['t_reached']} vs last metrics row {last}")
    print(f"summary.json: status {summary['status']['kind']}, t_reached {summary['t_reached']}")
    print("read_outputs: OK")


if __name__ == "__main__":
    main()
