"""Screenshots of an idle run's recording in the native Rerun viewer, for the README (needs xvfb-run).

Writes docs/recording_default.png (the layout a new user sees), docs/recording_compact.png (the same for the
example compact car, models/examples/compact_3cyl.toml), docs/recording_runup.png (the run-up's recording
as it opens), docs/recording_mode.png (the same layout with a
floor mode's tab picked), docs/recording_ods.png (with the ODS tab picked) and docs/recording_spectrum.png (the seat
spectrum, maximised). Each state other than the default is a blueprint file (.rbl) opened beside the recording;
each shot starts the viewer with a fresh home folder, so that no remembered layout or first-start notice shows,
and with the pointer over the empty top bar, so that no hover tooltip shows.

    uv run python scripts/recording_screenshots.py [OUT_DIR]
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from suv_mj.util.numbers import fixed

__all__ = ["main"]

SIZE = "1600x1000"
COMPACT = Path(__file__).resolve().parents[1] / "models" / "examples" / "compact_3cyl.toml"


#: Where the X pointer is put before the viewer starts (pixels): over the empty middle of the top bar, so that no
#: hover tooltip ("Hover position ...") opens over a view, as it does with the pointer left at the screen's centre.
POINTER = (1150, 14)
_WARP = ("import ctypes, os; x = ctypes.CDLL('libX11.so.6'); x.XOpenDisplay.restype = ctypes.c_void_p; "
         "d = ctypes.c_void_p(x.XOpenDisplay(None)); x.XDefaultRootWindow.restype = ctypes.c_ulong; "
         "x.XWarpPointer(d, ctypes.c_ulong(0), ctypes.c_ulong(x.XDefaultRootWindow(d)), 0, 0, 0, 0, {}, {}); "
         "x.XFlush(d); x.XCloseDisplay(d)")


def _shot(files: list[Path], out: Path, home: Path) -> None:
    import shlex

    viewer = [sys.executable, "-m", "rerun_cli", *map(str, files), "--window-size", SIZE, "--screenshot-to", str(out)]
    warp = [sys.executable, "-c", _WARP.format(*POINTER)]
    cmd = ["xvfb-run", "-a", "-s", f"-screen 0 {SIZE}x24", "sh", "-c", f"{shlex.join(warp)} && {shlex.join(viewer)}"]
    home = Path(tempfile.mkdtemp(dir=home))  # a fresh viewer state for each shot: nothing remembered from the last
    subprocess.run(cmd, check=True, timeout=180, env={**os.environ, "HOME": str(home)},
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    from PIL import Image

    # The viewer saves at 2x pixel density: halve it and keep 256 colours, a few hundred kB for the README.
    with Image.open(out) as im:
        small = im.convert("RGB").resize((im.width // 2, im.height // 2), Image.LANCZOS)
    small.quantize(256, method=Image.Quantize.FASTOCTREE).save(out, optimize=True)
    print(f"wrote {out}")


def main(argv: list[str] | None = None) -> int:
    """Record the default idle run and screenshot four viewer states into ``argv[0]`` (default docs/)."""
    import rerun.blueprint as rrb

    from suv_mj.dynamics import simulate
    from suv_mj.analyses import runup
    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.recording import record, runup_record
    from suv_mj.model import load
    from suv_mj.paper.vehicle import mode_references

    out = Path((argv or sys.argv[1:] or ["docs"])[0])
    out.mkdir(parents=True, exist_ok=True)
    model = load(None)
    ctx = AnalysisContext(model)
    run = simulate.idle(model)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        refs = mode_references(model)  # Table 3 beside the mode table, as suv-mj idle records it
        rrd = record.record_run(model, run, tmp / "recording.rrd", context=ctx, reference=refs[0] if refs else None)
        md, ids = ctx.modes, ctx.mode_ids
        views = [(f"/modes/{ids[k]}", f"{ids[k]} {fixed(md.frequency_hz[k])} Hz") for k in np.argsort(md.frequency_hz)]
        args = (views, *record.display_magnifications(model, run, context=ctx), model.excitation.frequency)
        qvel = run.qvel if run.qvel is not None else np.gradient(run.qpos, run.dt, axis=0)
        same = {"model": model, "signal_ranges": record.signal_ranges(run),  # as record_run lays it out
                "force_range": record.force_axis(record.floor_forces(model, ctx.system, run.qpos, qvel))}
        # The recording's own layout with another tab picked: what a user sees after one or two clicks.
        states = {"mode": record.blueprint(*args, **same, active="/modes/floor.bending"),
                  "ods": record.blueprint(*args, **same, active="/ods"),
                  "spectrum": rrb.Blueprint(rrb.Spatial2DView(
                      origin="/spectrum", name="Seat spectrum, last window (dB re 1 µm/s² rms, Hz)",
                      visual_bounds=rrb.VisualBounds2D(
                          x_range=[-record._SPECTRUM_LABEL_COLUMN - 3, record.SPECTRUM_MAX_HZ + 6],
                          y_range=[-record._SPECTRUM_SCALE * record.SPECTRUM_RANGE_DB - 9, 7.0])),
                      collapse_panels=True)}
        _shot([rrd], out / "recording_default.png", tmp)
        compact = load(COMPACT)  # another vehicle: its own magnifications and framing, by the same rules
        compact_rrd = record.record_run(compact, simulate.idle(compact), tmp / "compact.rrd")
        _shot([compact_rrd], out / "recording_compact.png", tmp)
        # the run-up as `suv-mj sweep --time-domain` records it (650-1100 rpm at the recommended rate), as it opens
        _shot([runup_record.record_run_up(model, runup.run_up(model), tmp / "runup.rrd")], out / "recording_runup.png",
              tmp)
        for name, bp in states.items():
            bp.save("suv_mj", tmp / f"{name}.rbl")
            _shot([rrd, tmp / f"{name}.rbl"], out / f"recording_{name}.png", tmp)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
