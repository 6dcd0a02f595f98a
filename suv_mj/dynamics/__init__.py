"""The model's equations of motion: MJCF and MuJoCo, time-domain runs, linearisation, the numpy assembly, Lagrange."""

__all__ = ["assembly", "context", "lagrange", "linear", "mjcf", "parametric", "simulate", "spectrum"]
