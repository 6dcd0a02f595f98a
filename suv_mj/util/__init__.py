"""What every layer uses and nothing of the vehicle: atomic files, run folders, numbers as text, figures, the MAC,
the result contract, the one error base, ports, assignment."""

__all__ = ["assignment", "errors", "figures", "io", "mac", "numbers", "ports", "results", "runs"]
