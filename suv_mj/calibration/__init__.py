"""Fitting the model: the unpublished geometry to target frequencies, and what the targets leave free."""

__all__ = ["calibrate"]
