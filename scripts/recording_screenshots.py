"""Screenshots of an idle run's recording in the native Rerun viewer, for the README (needs xvfb-run).

Writes docs/recording_default.png (the layout a new user sees), docs/recording_mode.png (a mode playing),
docs/recording_ods.png (the ODS playing) and docs/recording_spectrum.png (the seat spectrum, maximised).
Each state other than the default is a blueprint file (.rbl) opened beside the recording.

    uv run python scripts/recording_screenshots.py [OUT_DIR]
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path
from suv_mj.util.numbers import fixed

__all__ = ["main"]

SIZE = "1600x1000"


def _shot(files: list[Path], out: Path, home: Path) -> None:
    cmd = ["xvfb-run", "-a", "-s", f"-screen 0 {SIZE}x24", sys.executable, "-m", "rerun_cli", *map(str, files),
           "--window-size", SIZE, "--screenshot-to", str(out)]
    subprocess.run(cmd, check=True, timeout=180, env={**os.environ, "HOME": str(home)},
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    from PIL import Image

    # The viewer saves at 2x pixel density: halve it and keep 256 colours, a few hundred kB for the README.
    with Image.open(out) as im:
        small = im.convert("RGB").resize((im.width // 2, im.height // 2), Image.LANCZOS)
    small.quantize(256, method=Image.Quantize.FASTOCTREE).save(out, optimize=True)
    print(f"wrote {out}")


def _playing(model, origin: str, name: str):
    """One animated scene beside the mode table, playing on ``mode_phase``."""
    import rerun.blueprint as rrb

    from suv_mj.recording import record

    return rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(origin=origin, name=name, eye_controls=record._camera(model)),
                       rrb.TextDocumentView(origin="/modes", contents="$origin", name="Mode table",
                                            format_options=rrb.archetypes.TextDocumentFormat(monospace=True)),
                       column_shares=[3, 2]),
        rrb.TimePanel(state="collapsed", timeline=record.MODE_TIMELINE, playback_speed=record.PLAYBACK_SPEED,
                      fps=record.PHASE_FPS, loop_mode="all", play_state="playing"), collapse_panels=True)


def main(argv: list[str] | None = None) -> int:
    """Record the default idle run and screenshot four viewer states into ``argv[0]`` (default docs/)."""
    import numpy as np
    import rerun.blueprint as rrb

    from suv_mj.dynamics import linear, simulate
    from suv_mj.analyses import modeid, ods
    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.recording import record
    from suv_mj.model import load

    out = Path((argv or sys.argv[1:] or ["docs"])[0])
    out.mkdir(parents=True, exist_ok=True)
    model = load(None)
    run = simulate.idle(model)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rrd = record.record_run(model, run, tmp / "recording.rrd")
        sys_ = linear.linearize(model)
        md = linear.modes(sys_)
        ids = modeid.identify(model, sys_, md)
        views = [(f"/modes/{ids[k]}", f"{ids[k]} {fixed(md.frequency_hz[k])} Hz") for k in np.argsort(md.frequency_hz)]
        peak = max(b.peak_amplitude_m for b in ods.operating_deflection(model, context=AnalysisContext(model, sys_)).bodies.values())
        args = (views, 2000.0, record.DISPLAY_AMPLITUDE / peak, model.excitation.frequency)
        states = {"mode": _playing(model, "/modes/floor.bending", "floor.bending (timeline mode_phase)"),
                  "ods": _playing(model, "/ods", f"ODS {model.excitation.frequency:g} Hz (timeline mode_phase)"),
                  "spectrum": rrb.Blueprint(rrb.Spatial2DView(
                      origin="/spectrum", name="Seat spectrum, last window (dB re 1 µm/s² rms, Hz)",
                      visual_bounds=rrb.VisualBounds2D(
                          x_range=[-14.0, 106.0], y_range=[-record._SPECTRUM_SCALE * record.SPECTRUM_RANGE_DB - 9, 7.0])),
                      collapse_panels=True)}
        _shot([rrd], out / "recording_default.png", tmp)
        for name, bp in states.items():
            bp.save("suv_mj", tmp / f"{name}.rbl")
            _shot([rrd, tmp / f"{name}.rbl"], out / f"recording_{name}.png", tmp)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
