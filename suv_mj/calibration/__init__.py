"""Fitting the model: the unpublished geometry to the caller's target frequencies, and what the targets leave free."""

__all__ = ["calibrate"]
