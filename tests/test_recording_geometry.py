"""Where the recordings draw bodies and joints, for the paper's vehicle and the example vehicles."""

from pathlib import Path

import numpy as np
import pytest

from helpers import random_vehicle
from suv_mj.model import load, loads
from suv_mj.model.boxes import HINGE_HALF_LENGTH, body_boxes, hinge_axes

EXAMPLES = sorted((Path(__file__).parents[1] / "models" / "examples").glob("*.toml"))


RANDOM_SEEDS = (0, 7, 9)  # the random vehicles test_vehicles runs: joints, one-dof bodies, no joint


@pytest.fixture(scope="module", params=[None, *EXAMPLES, *RANDOM_SEEDS],
                ids=lambda p: "default" if p is None else f"random{p}" if isinstance(p, int) else p.stem)
def vehicle(request):
    if isinstance(request.param, int):
        return loads(random_vehicle(request.param), f"random{request.param}")
    return load(request.param)


def test_jointed_boxes_meet_at_the_joint_point(vehicle):
    """Parent and child touch along one axis at the joint's point (within 1 mm), without overlapping, and the point
    lies on both boxes' faces."""
    boxes = body_boxes(vehicle)
    for j in (j for j in vehicle.joints if j.parent in boxes):  # a joint to the ground has no parent box
        p, c = boxes[j.parent], boxes[j.child]
        point = np.asarray(j.point, float)
        for box in (p, c):
            assert np.all(point >= box.lower - 1e-3) and np.all(point <= box.upper + 1e-3), j.key
        meet = [a for a in range(3) if abs(p.upper[a] - c.lower[a]) <= 1e-3 or abs(c.upper[a] - p.lower[a]) <= 1e-3]
        if vehicle.source.startswith("random"):  # a random joint may sit where no face can go through it
            continue
        assert meet, j.key
        a = meet[0]
        assert min(abs(point[a] - p.lower[a]), abs(point[a] - p.upper[a])) <= 1e-3
        assert min(p.upper[a], c.upper[a]) - max(p.lower[a], c.lower[a]) <= 1e-3  # no overlap along it


def test_boxes_hold_the_declared_points_and_size(vehicle):
    """Each box holds its measurement points (except those a joint face cuts off, which then lie in the jointed
    neighbour's box) and the seat, and is at least the declared size except along a joint's axis."""
    boxes = body_boxes(vehicle)
    jointed = {b for j in vehicle.joints for b in (j.parent, j.child)}
    for name, body in vehicle.bodies.items():
        box = boxes[name]
        assert np.all(box.size > 0)
        for point in body.measurement_points:
            inside = [n for n, b in boxes.items()
                      if np.all(point >= b.lower - 1e-9) and np.all(point <= b.upper + 1e-9)]
            assert name in inside or (name in jointed and inside), (name, point)
        if name not in jointed:
            assert np.all(box.size >= body.size - 1e-12)
    seat = boxes[vehicle.seat.body]
    assert np.all(vehicle.seat.point >= seat.lower) and np.all(vehicle.seat.point <= seat.upper)


def test_paper_floor_segments_meet_where_the_joints_are():
    """On the paper's vehicle the mass-centred boxes left a 0.2 m gap at C1 and a 0.66 m overlap at C2."""
    model = load(None)
    boxes = body_boxes(model)
    for j in model.joints:
        assert boxes[j.parent].lower[0] == pytest.approx(j.point[0]) or boxes[j.parent].upper[0] == pytest.approx(
            j.point[0])
        assert boxes[j.child].upper[0] == pytest.approx(j.point[0])


def test_hinge_axes_run_through_the_joint_point(vehicle):
    for j in vehicle.joints:
        segs = hinge_axes(vehicle)[j.key]
        assert len(segs) == len(j.hinges)
        assert np.allclose(segs.mean(axis=1), j.point)
        assert np.allclose(np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1), 2 * HINGE_HALF_LENGTH)
