"""The README's mounts block: the hydromount example's FRF beside the constant-rate car's, and the numbers around it.

    uv run python scripts/mount_readme.py            # print the block
    uv run python scripts/mount_readme.py --write    # write docs/mount_frf.png and replace the block in README.md

Every number in the block is computed here: the seat FRF of models/examples/compact_hydromount.toml (its engine
mount's data sheet, K*(ω) exactly at every frequency) beside models/examples/compact_3cyl.toml (the same car, that
mount at its constant rate), the realisation MuJoCo integrates, both idle levels in both domains, and the static
state and linearity check of models/examples/suv_progressive_mounts.toml. tests/test_mounts.py recomputes the
frequency-domain lines.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
FIGURE = ROOT / "docs" / "mount_frf.png"
BEGIN, END = "<!-- mounts:begin -->", "<!-- mounts:end -->"
EXAMPLES = ROOT / "models" / "examples"
FREQUENCIES = (0.5, 50.0, 2000)


def models():
    from suv_mj.model import load

    return (load(EXAMPLES / "compact_3cyl.toml"), load(EXAMPLES / "compact_hydromount.toml"),
            load(EXAMPLES / "suv_progressive_mounts.toml"))


def frf_levels(model, f: np.ndarray) -> np.ndarray:
    """Seat level (dB re the model's reference) under the drive's amplitude at each frequency (frequency domain)."""
    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.dynamics.spectrum import level_db
    from suv_mj.model.excitation import gas_torque_amplitude

    sys_ = AnalysisContext(model).system
    return level_db(np.abs(sys_.frf(f)) * gas_torque_amplitude(model.excitation), model.seat.level_reference)


def frequency_lines(constant, hydro) -> list[str]:
    """The frequency-domain part (cheap: what the test recomputes)."""
    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.util.numbers import fixed, signed

    f = np.linspace(*FREQUENCIES[:2], FREQUENCIES[2])
    yc, yh = frf_levels(constant, f), frf_levels(hydro, f)
    fi = constant.excitation.frequency
    ic, ih = (float(np.interp(fi, f, y)) for y in (yc, yh))
    ctx_c, ctx_h = AnalysisContext(constant), AnalysisContext(hydro)
    bounce = {i: float(x) for i, x in zip(ctx_c.mode_ids, ctx_c.modes.frequency_hz)}["powertrain.bounce"]
    own = {i: float(x) for i, x in zip(ctx_h.mode_ids, ctx_h.modes.frequency_hz)}["powertrain.bounce"]
    band = (f > 0.8 * bounce) & (f < 1.25 * bounce)
    pc, ph = float(yc[band].max()), float(yh[band].max())
    law = hydro.connector("powertrain.engine_mount_z").characteristic.law
    k_idle = law.complex_stiffness(fi)
    return [f"- The data sheet: |K*| {fixed(abs(law.complex_stiffness(law.frequency[0])) / 1e3, 0)} N/mm at "
            f"{fixed(law.frequency[0], 0)} Hz, {fixed(abs(k_idle) / 1e3, 0)} N/mm and δ {fixed(np.degrees(np.angle(k_idle)), 1)}° "
            f"at the {fixed(fi, 0)} Hz idle, loss angle peaking at {fixed(law.loss_angle.max(), 1)}° at "
            f"{fixed(law.frequency[np.argmax(law.loss_angle)], 0)} Hz; the constant-rate car has "
            f"{fixed(constant.connector('powertrain.engine_mount_z').stiffness / 1e3, 0)} N/mm.",
            f"- Powertrain bounce: {fixed(bounce)} Hz at the constant rate, {fixed(own)} Hz with the data sheet (each mode "
            f"at its own frequency); the seat's peak near it {fixed(pc)} dB → {fixed(ph)} dB "
            f"({signed(ph - pc)} dB: the fluid column's damping).",
            f"- Seat level at the {fixed(fi, 0)} Hz idle (frequency domain): {fixed(ic)} dB → {fixed(ih)} dB "
            f"({signed(ih - ic)} dB)."]


def time_lines(constant, hydro, progressive) -> list[str]:
    """The time-domain part: both idle runs, the realisation, the progressive SUV's static state and linearity."""
    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.analyses.linearity import linearity
    from suv_mj.analyses.mount_report import mount_report
    from suv_mj.dynamics import linear, simulate
    from suv_mj.dynamics.operating_point import operating_point
    from suv_mj.util.numbers import fixed, signed

    out = []
    r = mount_report(hydro).realisations["powertrain.engine_mount_z"]
    out.append(f"- MuJoCo integrates the data sheet as a network of {r.branches} internal nodes: |K*| within "
               f"{fixed(100 * r.magnitude_error)} %, δ within {fixed(r.loss_angle_error)}° over "
               f"{fixed(r.band[0], 0)}–{fixed(r.band[1], 0)} Hz (`suv-mj idle` prints it when the model loads).")
    for name, m in (("constant rate", constant), ("data sheet", hydro)):
        ctx = AnalysisContext(m)
        td, fd = simulate.idle(m, context=ctx).level_db, linear.seat_level(m, context=ctx)[0]
        out.append(f"- `suv-mj idle`, {name}: time domain {fixed(td, 3)} dB, frequency domain {fixed(fd, 3)} dB "
                   f"({signed(td - fd, 3)} dB).")
    op = operating_point(progressive)
    x = ", ".join(f"`{k.split('.')[1]}` {fixed(1e3 * c.deflection[0])} mm" for k, c in op.connectors.items()
                  if c.travel is not None)
    check = linearity(progressive)
    dep = ", ".join(f"{signed(d, 3)}" for a, d in zip(check.factors, check.departure_db) if a != 1.0)
    out.append(f"- `suv_progressive_mounts.toml` under gravity and its 40 N·m mean drive torque: static deflection {x}; "
               f"its idle linearity check at 0.5× and 2× the drive departs {dep} dB from linear scaling.")
    return out


def figure(constant, hydro):
    """The seat FRF of both cars, the idle frequency marked."""
    from suv_mj.util.figures import subplots

    f = np.linspace(*FREQUENCIES[:2], FREQUENCIES[2])
    fig, ax = subplots(figsize=(8, 4), layout="constrained")
    ax.plot(f, frf_levels(constant, f), lw=1.6, label="engine mount at its constant rate (compact_3cyl.toml)")
    ax.plot(f, frf_levels(hydro, f), lw=1.6, label="engine mount as its data sheet (compact_hydromount.toml)")
    fi = constant.excitation.frequency
    ax.axvline(fi, color="0.3", ls="--", lw=1)
    ax.text(fi, ax.get_ylim()[1], f" idle {fi:g} Hz", va="top", fontsize=9)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("seat level under the drive (dB re 1 µm/s²)")
    ax.set_title("Compact car: seat FRF with a hydraulic engine mount's K*(ω), exact at every frequency", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def block(constant, hydro, progressive) -> str:
    lines = ["![The compact car's seat FRF, engine mount at its constant rate and as its data sheet](docs/mount_frf.png)",
             "", *frequency_lines(constant, hydro), *time_lines(constant, hydro, progressive), "",
             "Generated by `uv run python scripts/mount_readme.py --write`; do not edit by hand."]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="write docs/mount_frf.png and README.md's block")
    args = p.parse_args(argv)
    constant, hydro, progressive = models()
    text = block(constant, hydro, progressive)
    print(text)
    if args.write:
        from suv_mj.util.blocks import refresh_block
        from suv_mj.util.figures import save_figure

        save_figure(figure(constant, hydro), FIGURE, dpi=110, metadata={"Software": None})
        refresh_block(README, text, markers=(BEGIN, END))
        print(f"wrote {FIGURE} and {README}'s block", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
