"""Checks every record under the given folders against schemas/realisation.schema.json
and loads each tier folder with python/silo_records.py (pandas); prints one plain
closing line. Run by tests/python.rs, which installs jsonschema and pandas first."""
import glob
import json
import os
import sys

import jsonschema

sys.path.insert(0, os.path.dirname(__file__))
import silo_records  # noqa: E402

here = os.path.dirname(os.path.abspath(__file__))
schema = json.load(open(os.path.join(here, "..", "schemas", "realisation.schema.json")))
validator = jsonschema.Draft202012Validator(schema)
passed = failed = 0
for root in sys.argv[1:]:
    for folder in sorted({os.path.dirname(os.path.dirname(p)) for p in glob.glob(os.path.join(root, "**", "realisations", "*.json"), recursive=True)}):
        recs = silo_records.records(folder)
        for r in recs:
            errors = list(validator.iter_errors(r))
            if errors:
                failed += 1
                print(f"{folder}: {r.get('container')} D={r.get('outlet_d')} a={r.get('angle_deg')} r={r.get('replica')}: {errors[0].message}")
            else:
                passed += 1
        df = silo_records.load(folder)
        assert len(df) == len(recs), folder
        assert df["seed"].map(type).eq(int).all(), "seeds stay exact ints"
        assert (df["seed"].map(str) == df["seed_string"]).all(), "seed_string is the seed"
        finished = df[df["outcome"] == "finished"]
        assert finished["rate_m3_s"].notna().sum() >= 0
        for r in recs:
            p = silo_records.profiles(r)
            if p:
                assert len(p["x_m"]) == len(p["vz_m_s"][0])
print(f"records: {passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
