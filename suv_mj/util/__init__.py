"""What every layer uses and nothing of the vehicle: atomic files, run folders, ports, assignment, numbers, figures."""

__all__ = ["assignment", "io", "ports", "runs"]
