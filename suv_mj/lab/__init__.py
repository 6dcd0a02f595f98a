"""The NVH lab: a virtual hammer test, UFF exchange with test labs, the model against a test, run against run."""

__all__ = ["compare", "hammer", "labtest", "uff"]
