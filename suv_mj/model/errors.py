"""The model layer's error: a model file or override that cannot be used."""

from __future__ import annotations

from ..util.errors import SuvMjError

__all__ = ["ModelError"]


class ModelError(SuvMjError, ValueError):
    """A model file or override that cannot be used; the message is one line naming the file/key."""
