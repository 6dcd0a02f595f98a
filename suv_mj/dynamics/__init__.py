"""The model's equations of motion: MJCF and MuJoCo, time-domain runs, linearisation, the numpy assembly, Lagrange."""

__all__ = ["assembly", "connector_mjcf", "context", "equilibrium", "frequency_dependent", "lagrange", "linear", "mjcf",
           "network", "parametric", "realisation", "simulate", "spectrum"]
