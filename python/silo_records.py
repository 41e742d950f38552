"""Load silo's realisation records into pandas (standard library + pandas only).

    import silo_records
    df = silo_records.load("results/quick/runs/fig4_5_rates/quick")
    df.groupby(["container", "outlet_d", "angle_deg"])["rate_m3_s"].mean()

One row per realisation of the folder's records (every `realisations/*.json`), with
the units in the column names; `profiles(record)` turns a record's summed velocity
profiles into means (m/s) with their counts. Seeds are Python ints (exact); each
record also carries its seed as a string (`seed_string`) for readers whose JSON numbers
are doubles.
"""
import glob
import json
import os

COLUMNS = {
    "container": "container",
    "outlet_d": "outlet_d",
    "angle_deg": "angle_deg",
    "replica": "replica",
    "seed": "seed",
    "seed_string": "seed_string",
    "variant": "variant",
    "outcome": "outcome",
    "grains": "grains",
    "end_count": "end_count",
    "dt": "dt_s",
    "steps": "steps",
    "grain_steps": "grain_steps",
    "discharge_time": "discharge_time_s",
}


def records(folder):
    """Every record of a tier folder, as dicts, in file-name order."""
    out = []
    for path in sorted(glob.glob(os.path.join(folder, "realisations", "*.json"))):
        with open(path) as f:
            out.append(json.load(f))
    return out


def row(r):
    """One record as a flat dict with units in the keys."""
    d = {new: r.get(old) for old, new in COLUMNS.items()}
    s = r.get("settling") or {}
    d["settle_time_s"] = s.get("time")
    d["settle_speed_p99_m_s"] = s.get("speed_p99")
    d["settle_hit_time_limit"] = s.get("hit_time_limit")
    rate = r.get("rate") or {}
    d["rate_m3_s"] = rate.get("rate")
    d["grains_left"] = r["remaining"][-1][1] if r["remaining"] else None
    return d


def load(folder):
    """A pandas DataFrame of a tier folder's records."""
    import pandas as pd

    return pd.DataFrame([row(r) for r in records(folder)])


def profiles(r):
    """A record's velocity profiles as means: {"x_m": [...], "slices_m": [...],
    "vz_m_s": [[...]], "vx_m_s": [[...]], "count": [[...]]}; None without profiles.
    A bin with no grain-frame has mean None."""
    p = r.get("profiles")
    if not p:
        return None
    mean = lambda s, c: [[(a / n if n else None) for a, n in zip(sr, cr)] for sr, cr in zip(s, c)]
    nbins = len(p["count"][0]) if p["count"] else 0
    return {
        "x_m": [p["x0"] + (b + 0.5) * p["bin_width"] for b in range(nbins)],
        "slices_m": p["slices"],
        "vz_m_s": mean(p["sum_vz"], p["count"]),
        "vx_m_s": mean(p["sum_vx"], p["count"]),
        "count": p["count"],
    }
