#!/usr/bin/env bash
# Builds the installable Blender add-on zip from blender/skelblend_addon/ (Blender: Edit > Preferences >
# Add-ons > Install..., docs/blender.md). Usage: scripts/blender_addon.sh [OUT_DIR] (default
# build/blender); prints the zip's path. The zip is a build output: never committed. tests/blender/run_test.sh
# builds it this way and installs it in Blender.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out_dir="${1:-$root/build/blender}"
mkdir -p "$out_dir"
version=$(python3 - "$root/blender/skelblend_addon/__init__.py" <<'PY'
import ast, sys
tree = ast.parse(open(sys.argv[1], encoding="utf-8").read())
for node in tree.body:
    if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "bl_info":
        print(".".join(str(v) for v in ast.literal_eval(node.value)["version"]))
PY
)
zip="$out_dir/skelblend_addon-$version.zip"
# The package folder at the top of the zip, as Blender's installer expects; no caches.
python3 - "$root/blender" "$zip" <<'PY'
import os, sys, zipfile
src, dst = sys.argv[1], sys.argv[2]
tmp = dst + ".tmp"
with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
    pkg = os.path.join(src, "skelblend_addon")
    for dirpath, dirnames, files in os.walk(pkg):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__")
        for f in sorted(files):
            if f.endswith(".py"):
                full = os.path.join(dirpath, f)
                z.write(full, os.path.relpath(full, src))
os.replace(tmp, dst)
PY
echo "$zip"
