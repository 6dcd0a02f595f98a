"""Shared fixtures: the shipped model (loaded once) and helpers to write corrupted copies of it."""

from __future__ import annotations

from pathlib import Path

import pytest

from suv_mj.model import DEFAULT_MODEL_PATH, load

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def model():
    return load()


@pytest.fixture(scope="session")
def model_text() -> str:
    return DEFAULT_MODEL_PATH.read_text()


@pytest.fixture
def write_model(tmp_path, model_text):
    """Write a variant of the shipped model file: ``write_model(old, new)`` replaces one exact snippet."""

    def _write(old: str | None = None, new: str = "", text: str | None = None) -> Path:
        body = model_text if text is None else text
        if old is not None:
            assert old in body, f"snippet not in the model file: {old!r}"
            body = body.replace(old, new, 1)
        path = tmp_path / "variant.toml"
        path.write_text(body)
        return path

    return _write
