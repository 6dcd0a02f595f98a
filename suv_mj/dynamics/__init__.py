"""The model's equations of motion: MJCF and MuJoCo, time-domain runs, linearisation, the numpy assembly, Lagrange."""

__all__ = ["assembly", "connector_mjcf", "context", "drive", "equilibrium", "frequency_dependent", "lagrange", "linear",
           "mjcf", "network", "order_run", "orders", "parametric", "realisation", "simulate", "spectrum"]
