#!/usr/bin/env bash
# furrow tests — `furrow run` on a tiny plow scene with fields and snapshots, then ParaView's readers
# (VTK's, Debian's python3-vtk9) read the files back (tests/paraview_readers.py).
# Usage: paraview_readers.sh FURROW_BINARY SCRATCH_FOLDER. Exit 77 (ctest: skipped) only when python3-vtk9
# is not installed; installed but not importable is a failure.
set -euo pipefail
furrow=$1
scratch=$2
python=/usr/bin/python3   # Debian's python, the one python3-vtk9 installs into
here=$(cd "$(dirname "$0")" && pwd)
if ! "$python" -c "import vtkmodules.vtkIOXML" 2>/dev/null; then
  if dpkg -s python3-vtk9 >/dev/null 2>&1; then
    echo "FAIL: python3-vtk9 is installed but $python cannot import vtkmodules.vtkIOXML:"
    "$python" -c "import vtkmodules.vtkIOXML" || true
    exit 1
  fi
  echo "SKIPPED: python3-vtk9 is not installed (apt-get install python3-vtk9, or bash scripts/install-deps.sh)"
  exit 77
fi
rm -rf "$scratch"
mkdir -p "$scratch"
. "$here/tiny_scene.sh"
{
  tiny_scene paraview 2.0
  cat <<'TOML'
snapshot_interval = 3000
[fields]
enabled = true
frame = "plow"
cell_size = 0.5
x_min = -4.0
x_max = 5.0
y_min = -4.0
y_max = 4.0
sample_interval = 500
start = 0.0
TOML
} > "$scratch/tiny.toml"
"$furrow" run "$scratch/tiny.toml" -o "$scratch/run" -q
"$python" "$here/paraview_readers.py" "$scratch/run"
