"""What the engineer asks of one model: the idle run, modes and their names, energies, FRF, ODS, points, sweep, run-up."""

__all__ = [
    "context", "energy", "frf_run", "idle_axes", "idle_common", "idle_run", "mode_export", "mode_table", "modeid",
    "ods", "plots", "points", "runup", "shape_views", "sweep", "transient",
]
