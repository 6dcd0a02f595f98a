"""Every measurement point lies on its own body: inside the box the loader checks (mass centre ± size/2, plus
``MEASUREMENT_BOX_MARGIN`` of the body's largest size) and inside the box the recordings and figures draw, on every
shipped model; a point far outside its body is refused in one line naming its key."""

from pathlib import Path

import numpy as np
import pytest

from suv_mj.model import MEASUREMENT_BOX_MARGIN, ModelError, load, loads
from suv_mj.model.boxes import body_boxes

ROOT = Path(__file__).resolve().parents[1]
#: Every vehicle the repository ships (the calibration and modal-test files in models/ are no vehicles).
SHIPPED = sorted(p for p in [*ROOT.glob("models/*.toml"), *ROOT.glob("models/examples/*.toml"),
                             *ROOT.glob("models/tests/*.toml")] if "[meta]" in p.read_text(encoding="utf-8"))


def test_the_shipped_vehicles_are_found():
    names = {p.relative_to(ROOT).as_posix() for p in SHIPPED}
    assert {"models/suv_idle.toml", "models/suv_idle_modal.toml", "models/examples/compact_3cyl.toml"} <= names


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_point_lies_within_its_bodys_box_and_margin(path):
    """The gap from each point to its body's box (mass centre ± size/2), computed here from the file, is at most
    the margin; and the drawn box of the body (faces through its joints) holds it, so no point sits across a joint
    on the neighbouring segment (the rear floor's points sat ahead of joint C2 on the middle floor)."""
    model = load(path)
    boxes = body_boxes(model)
    for name, body in model.bodies.items():
        size, com = np.asarray(body.size, float), np.asarray(body.com, float)
        for i, p in enumerate(np.asarray(body.measurement_points, float).reshape(-1, 3)):
            gap = np.linalg.norm(np.maximum(np.abs(p - com) - size / 2, 0.0))
            assert gap <= MEASUREMENT_BOX_MARGIN * size.max(), (path.name, name, i, gap)
            box = boxes[name]
            assert np.all(p >= box.lower - 1e-9) and np.all(p <= box.upper + 1e-9), (path.name, name, i, p)


def test_the_rear_floor_points_lie_behind_the_joint_they_hang_from(model):
    """Issue 33: the rear floor's points sat at x = -1.75 m, joint C2's prior, ahead of its calibrated point."""
    c2 = next(j for j in model.joints if j.child == "rear_floor")
    xs = np.asarray(model.bodies["rear_floor"].measurement_points)[:, 0]
    assert np.all(xs < c2.point[0])
    assert "C2" in model.provenance["rear_floor.measurement_points"]


@pytest.mark.parametrize("point", ["[-37.8, 0.75, 0.45]", "[0.58, 0.45, 0.92]"],
                         ids=["a slipped decimal point", "the powertrain's corner"])
def test_a_point_far_outside_its_body_is_refused_in_one_line(point):
    text = (ROOT / "models" / "suv_idle.toml").read_text(encoding="utf-8")
    old = "[-3.78, 0.75, 0.45]"
    assert text.count(old) == 1
    with pytest.raises(ModelError) as err:
        loads(text.replace(old, point), "bad.toml")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("bad.toml: rear_floor.measurement_points[2]:")
    assert "outside the box of 'rear_floor'" in msg


def test_a_point_within_the_margin_is_kept():
    """0.05 m beyond the shipped 0.55 m gap of the rear floor's rear corner (the margin is 0.9 m there)."""
    text = (ROOT / "models" / "suv_idle.toml").read_text(encoding="utf-8")
    m = loads(text.replace("[-3.78, 0.75, 0.45]", "[-3.83, 0.75, 0.45]"), "ok.toml")
    assert m.bodies["rear_floor"].measurement_points[2][0] == pytest.approx(-3.83)
