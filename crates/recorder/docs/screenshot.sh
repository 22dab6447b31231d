#!/usr/bin/env bash
# Regenerates the README's screenshot: the square run, rendered by the Rerun viewer headless with the software
# Vulkan driver, cropped to the world view and plots (the viewer's notifications sit at the top right), shrunk.
# Needs: the viewer (`pip install rerun-sdk==0.36.3`), Pillow (`pip install pillow`) and a Vulkan driver
# (`apt-get install -y mesa-vulkan-drivers libvulkan1`).
set -euo pipefail
cd "$(dirname "$0")/../../.."
work=$(mktemp -d)
cargo run -q -- run square --out "$work" > /dev/null
WGPU_BACKEND=vulkan rerun --headless --window-size 1400x900 --screenshot-to "$work/shot.png" "$work/square.rrd" > /dev/null 2>&1
python3 - "$work/shot.png" crates/recorder/docs/square.png <<'PY'
import sys
from PIL import Image
im = Image.open(sys.argv[1]).convert("RGB")
w, h = im.size
im = im.crop((0, 0, int(w * 0.762), int(h * 0.73)))   # world view, plots, time panel header; no notifications
im = im.resize((im.width * 1000 // im.width, im.height * 1000 // im.width), Image.LANCZOS)
im.quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(sys.argv[2], optimize=True)
PY
rm -rf "$work"
ls -l crates/recorder/docs/square.png
