"""Why the MJCF keeps gravity off for a preloaded model: what gravity on, with every tendon's free length offset by its
static deflection, would change (issue 35).

    uv run python scripts/preload_convention.py [MODEL]     # default models/examples/suv_progressive_mounts.toml

Both MJCFs hold the same static state at the declared geometry (the paper's convention: it is the loaded one):

- **as generated** (gravity off): the connectors carry no static tension; each force curve is realised about its
  operating point (here at its tangent stiffness, ``realise=False``, to compare linear systems);
- **gravity on**: each tendon's free length offset by its static deflection (springlength L₀ − F₀/k, F₀ its static
  tension), each joint hinge's spring reference by its static rotation, so that the declared geometry is again an
  equilibrium, now under gravity and the preloads.

It prints the residual force of the second at the declared geometry (the equilibrium check), the stiffness terms the
preloads and gravity add in MuJoCo's linearisation (a tendon of tension F₀ across the site spacing L is also a
sideways spring F₀/L, no mount has: the spacing is a modelling device), and the seat level and the lowest modes of
both.
"""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
from lxml import etree

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    from suv_mj.dynamics import linear, mjcf
    from suv_mj.dynamics.equilibrium import generalized_force
    from suv_mj.dynamics.operating_point import operating_point
    from suv_mj.model import load

    argv = sys.argv[1:] if argv is None else argv
    model = load(argv[0] if argv else ROOT / "models" / "examples" / "suv_progressive_mounts.toml")
    point = operating_point(model)
    s = model.static
    root = etree.fromstring(mjcf.generate(model, realise=False).encode())
    root.find("option").set("gravity", f"0 0 {-s.g if s and s.gravity else 0.0!r}")
    length = model.solver.connector_length
    for c in model.connectors:
        st = point.connectors[c.key]
        for i in range(c.count):
            t = root.find(f".//tendon/spatial[@name='{c.key}.{i}']")
            k = float(t.get("stiffness"))
            t.set("springlength", repr(float(length - st.force[i] / k)))  # tension F0 at the declared length
    q = point.q
    for j in model.joints:
        for axis, h in j.hinges.items():
            name = f"{j.child}.{axis}"
            root.find(f".//joint[@name='{name}']").set("springref", repr(float(-q[model.structure.index(name)])))
    loaded = mujoco.MjModel.from_xml_string(etree.tostring(root, encoding="unicode"))
    if s is not None and s.mean_torque:  # the mean drive torque as a constant control
        ctrl = np.array([s.mean_torque])
    else:
        ctrl = np.zeros(loaded.nu)
    data = mujoco.MjData(loaded)
    f0 = generalized_force(loaded, data, np.zeros(loaded.nq), ctrl)
    print(f"gravity on, free lengths offset: largest generalized force left at the declared geometry "
          f"{np.max(np.abs(f0)):.3g} (of loads up to {np.max(np.abs(point.load)):.3g}): an equilibrium")
    plain = linear.linearize(model, mj_model=mjcf.compile_model(model, realise=False))
    pre = linear.linearize(model, mj_model=loaded)
    dK = pre.K - plain.K
    print(f"stiffness the preloads and gravity add: largest |ΔK| {np.max(np.abs(dK)):.4g} (of |K| up to "
          f"{np.max(np.abs(plain.K)):.4g})")
    for c in model.connectors:
        F0 = point.connectors[c.key].force
        if c.kind == "mount":
            print(f"  {c.key}: static tension {', '.join(f'{x:+.0f}' for x in F0)} N, sideways {', '.join(f'{abs(x) / length / 1e3:.1f}' for x in F0)} kN/m "
                  f"across the {length * 1e3:g} mm spacing (axial {c.stiffness / 1e3:.0f} kN/m)")
    for name, sys_ in (("as generated (gravity off)", plain), ("gravity on, lengths offset", pre)):
        level = linear.seat_level(model, sys_)[0]
        f = linear.modes(sys_).frequency_hz
        print(f"{name:28s}: seat level {level:.3f} dB; lowest modes {', '.join(f'{x:.2f}' for x in f[:6])} Hz")
    return 0


if __name__ == "__main__":
    sys.exit(main())
