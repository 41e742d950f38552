"""Validates every message of the given MCAP trajectories: `foxglove.*` messages against
Foxglove's official JSON schemas (the npm package @foxglove/schemas, fetched once into
CACHE_DIR and checked against its registry checksum), silo's own (`silo.*`) against the
schema each file carries. Ends with "N messages valid, M failed"; exit status 1 if any
failed. Run by tests/python.rs, which installs jsonschema and mcap first.

usage: check_mcap.py CACHE_DIR FILE.mcap...
"""

import base64
import hashlib
import io
import json
import os
import sys
import tarfile
import urllib.request

import jsonschema
from mcap.reader import make_reader

VERSION = "2.1.0"
URL = f"https://registry.npmjs.org/@foxglove/schemas/-/schemas-{VERSION}.tgz"
# The registry's `dist.integrity` of that version.
INTEGRITY = "sha512-Av19oG2AdRG5k/36iR/44bRrQB8fI7B5kad1gamXg9morMzklYlhl9+s578eXCR/V8RIeUo+zoUIf1UUt6gyZQ=="


def package(cache):
    path = os.path.join(cache, f"foxglove-schemas-{VERSION}.tgz")
    if not os.path.exists(path):
        os.makedirs(cache, exist_ok=True)
        data = urllib.request.urlopen(URL, timeout=60).read()
        with open(path + ".tmp", "wb") as f:
            f.write(data)
        os.replace(path + ".tmp", path)
    data = open(path, "rb").read()
    digest = "sha512-" + base64.b64encode(hashlib.sha512(data).digest()).decode()
    if digest != INTEGRITY:
        sys.exit(f"{path}: checksum {digest} is not the registry's {INTEGRITY}")
    return data


def official_schemas(cache):
    """The package's JSON schemas, by title (e.g. foxglove.SceneUpdate)."""
    with tarfile.open(fileobj=io.BytesIO(package(cache))) as tar:
        js = tar.extractfile("package/dist/jsonschema/index.js").read().decode()
    schemas = {}
    decoder = json.JSONDecoder()
    pos = 0
    while True:
        pos = js.find("\nexports.", pos)
        if pos < 0:
            break
        eq = js.find(" = ", pos)
        name = js[pos + len("\nexports."):eq]
        if js.startswith("{", eq + 3):
            obj, end = decoder.raw_decode(js, eq + 3)
            schemas[obj.get("title", "foxglove." + name)] = obj
            pos = end
        else:
            pos = eq
    return schemas


def main():
    cache, files = sys.argv[1], sys.argv[2:]
    official = official_schemas(cache)
    validators = {t: jsonschema.Draft7Validator(s) for t, s in official.items()}
    # Self-check: the official schema rejects a malformed message.
    bad = {"deletions": [], "entities": [{"spheres": "not a list"}]}
    if validators["foxglove.SceneUpdate"].is_valid(bad):
        sys.exit("self-check: the official SceneUpdate schema accepted a malformed message")
    valid = failed = 0
    seen = set()
    for f in files:
        with open(f, "rb") as stream:
            reader = make_reader(stream)
            for schema, channel, message in reader.iter_messages():
                seen.add((channel.topic, schema.name))
                if schema.name.startswith("foxglove."):
                    v = validators.get(schema.name)
                    if v is None:
                        print(f"{f}: {channel.topic}: no official schema {schema.name}")
                        failed += 1
                        continue
                else:
                    v = jsonschema.Draft202012Validator(json.loads(schema.data))
                errors = list(v.iter_errors(json.loads(message.data)))
                if errors:
                    failed += 1
                    print(f"{f}: {channel.topic} at {message.log_time}: {errors[0].message}")
                else:
                    valid += 1
    for topic, name in sorted(seen):
        print(f"{topic}: {name}")
    print(f"{valid} messages valid, {failed} failed")
    sys.exit(1 if failed or not valid else 0)


if __name__ == "__main__":
    main()
