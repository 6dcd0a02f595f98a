"""The paper's vehicle: which models are it, and what the paper brings to the generic commands run on them.

A model is the paper's vehicle when it has the paper's structure (sec. 3), whatever its numbers: the six bodies
with the paper's 13 coordinates (those schema 1 gave every file, :data:`suv_mj.model.schema1.PAPER_DOFS`), the
middle floor hung from the front floor by joint ``c1`` and the rear floor from the middle floor by ``c2``, and the
gas torque on the powertrain pitch. Both shipped calibrations (``models/suv_idle.toml``,
``models/suv_idle_modal.toml``) and any ``--set``/``--scale`` of them are; ``models/examples/suv_6dof_powertrain.toml``
(the same car with a six-motion powertrain) is not: the paper's tables describe its 13-coordinate model.

On the paper's vehicle the command line (``suv_mj.cli``) composes, from the paper's tables
(:mod:`~suv_mj.paper.tables`), what the generic analyses and studies take as plain data: Table 3 beside the modes
(:func:`mode_references`, :func:`test_reference`), Tables 3 and 5 beside the optimum (:func:`table5_columns`), the
paper's optimum as a reference design (:func:`paper_optimum`, Table 4's ratios, erratum 3) and the name of the
design box (:func:`design_space`). On any other vehicle each gives nothing, and the commands print their own
columns only.
"""

from __future__ import annotations

from types import MappingProxyType

from ..analyses.reference import ReferenceColumn
from ..model import Model
from ..model.schema1 import PAPER_DOFS, PAPER_DRIVE
from . import tables

__all__ = ["BOX_LABEL", "design_space", "is_paper_vehicle", "mode_references", "paper_optimum", "table5_columns",
           "test_reference"]

#: The design box of the paper's vehicle: its file declares Table 4's eight variables and bounds (erratum 4).
BOX_LABEL = "Table 4's box"
#: The paper's floor joints (sec. 3): child → (joint, parent).
_JOINTS = {"middle_floor": ("c1", "front_floor"), "rear_floor": ("c2", "middle_floor")}


def is_paper_vehicle(model: Model) -> bool:
    """Whether ``model`` has the paper's structure (its bodies, coordinates, floor joints and drive)."""
    st = model.structure
    return (dict(st.dofs) == {b: tuple(d) for b, d in PAPER_DOFS.items()} and st.drive == PAPER_DRIVE
            and {c: (st.joint_of[c], p) for c, p in st.parent.items()} == _JOINTS)


def mode_references(model: Model) -> tuple[ReferenceColumn, ...]:
    """Table 3's simulation and experiment columns on the paper's vehicle (the ``modes`` table, ``summary.json``,
    the recording's mode table); nothing on another vehicle."""
    if not is_paper_vehicle(model):
        return ()
    return (ReferenceColumn("paper_simulation_hz", "paper sim", "paper, simulation", "Table 3, simulated",
                            MappingProxyType({k: sim for k, (sim, _) in tables.TABLE3.items()})),
            test_reference(model))


def test_reference(model: Model) -> ReferenceColumn | None:
    """Table 3's experiment column (the paper's hammer test) on the paper's vehicle, beside ``hammer``'s modes."""
    if not is_paper_vehicle(model):
        return None
    return ReferenceColumn("paper_experiment_hz", "paper exp", "paper, experiment", "Table 3",
                           MappingProxyType({k: exp for k, (_, exp) in tables.TABLE3.items()}))


def table5_columns(model: Model) -> tuple[ReferenceColumn, ...]:
    """Table 5's present (Table 3's simulation column) and optimal columns beside the optimum's modes."""
    if not is_paper_vehicle(model):
        return ()
    return (ReferenceColumn("paper_table5_present_hz", "T5 present", "Table 5, present", "Table 5",
                            MappingProxyType({k: sim for k, (sim, _) in tables.TABLE3.items()})),
            ReferenceColumn("paper_table5_optimal_hz", "T5 optimal", "Table 5, optimal", "Table 5",
                            MappingProxyType(dict(tables.TABLE5_OPTIMAL))))


def paper_optimum(model: Model):
    """The paper's optimum on the paper's vehicle, a :class:`~suv_mj.studies.design.ReferenceDesign`: Table 4's
    ratios applied to the model's present values (erratum 3); None on another vehicle."""
    from ..studies.design import ReferenceDesign

    if not is_paper_vehicle(model):
        return None
    return ReferenceDesign("paper", "Table 4 ratios", MappingProxyType(dict(tables.TABLE4_RATIOS)))


def design_space(ps, study: str = "the studies"):
    """The model file's design variables (:meth:`~suv_mj.studies.design.DesignSpace.declared`), called Table 4's
    box on the paper's vehicle."""
    from ..studies.design import DesignSpace

    if is_paper_vehicle(ps.model):
        return DesignSpace.declared(ps, BOX_LABEL, study=study)
    return DesignSpace.declared(ps, study=study)
