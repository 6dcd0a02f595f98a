"""Rerun recordings (.rrd) of the idle run and the run-up, with their layouts."""

__all__ = ["record", "runup_record"]
