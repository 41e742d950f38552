#!/usr/bin/env python3
"""Compare the realisation records of two results folders (e.g. before and after a
change of bits): W per system, jams in the independent realisations, settling time
and cost. Standard library only.

    git worktree add /tmp/before <commit> && \
      python3 scripts/compare_records.py /tmp/before/results/quick results/quick
"""
import glob
import json
import math
import statistics as st
import sys
from math import comb

# Variants that reuse the reference's packings (or are the reference's bits): left
# out of the W ratios so that no system counts twice.
SHARED = {"removal2", "settle0.4", "skin0.1", "skin0.4", "crn"}


def load(root):
    out = {}
    for f in glob.glob(root + "/runs/*/*/realisations/*.json"):
        r = json.load(open(f))
        exp = f.split("/runs/")[1].split("/")[0]
        key = (exp, r.get("variant") or "reference", r["container"], r["outlet_d"], r["angle_deg"])
        out.setdefault(key, []).append(r)
    return out


def independent_jams(d):
    jams = n = 0
    for k, v in d.items():
        if k[0] != "speed_accuracy" or k[1] == "reference":
            n += len(v)
            jams += sum(r["outcome"] == "jammed" for r in v)
    return jams, n


def settling(d):
    steps = total = 0
    times, hit = [], 0
    for v in d.values():
        for r in v:
            if r["settling"]:
                s = r["settling"]
                steps += s["time"] / r["dt"] * r["grains"]
                times.append(s["time"])
                hit += s["hit_time_limit"]
            total += r["grain_steps"]
    return steps, total, times, hit


def main(old_root, new_root):
    old, new = load(old_root), load(new_root)
    ratios = []
    for k in sorted(old, key=str):
        if k[1] in SHARED:
            continue
        wo = [r["rate"]["rate"] for r in old[k] if r["rate"]]
        wn = [r["rate"]["rate"] for r in new.get(k, []) if r["rate"]]
        if wo and wn:
            ratios.append(st.mean(wn) / st.mean(wo))
    print(f"W(new)/W(old) over {len(ratios)} systems: mean {st.mean(ratios):.4f}, "
          f"sd {st.stdev(ratios):.4f}, se {st.stdev(ratios) / math.sqrt(len(ratios)):.4f}")
    jo, no = independent_jams(old)
    jn, nn = independent_jams(new)
    t = jo + jn
    # Two-sided conditional binomial test of equal jam rates (equal n).
    p = sum(comb(t, k) for k in range(t + 1) if comb(t, k) <= comb(t, jn)) / 2**t if t else 1.0
    print(f"jams in independent realisations: old {jo}/{no}, new {jn}/{nn}; "
          f"two-sided conditional binomial p = {p:.3f}")
    so, go, to, ho = settling(old)
    sn, gn, tn, hn = settling(new)
    print(f"settling: median time old {st.median(to):.3f} s, new {st.median(tn):.3f} s; "
          f"hit the cap old {ho}, new {hn} of {len(tn)}; share of grain-steps old "
          f"{100 * so / go:.1f}%, new {100 * sn / gn:.1f}%; all grain-steps new/old {gn / go:.3f}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
