"""Rerun recordings (.rrd) of the idle run and the run-up, with their layouts."""

__all__ = ["axes", "record", "runup_record"]
