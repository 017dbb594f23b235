"""Paths as the command line prints them."""

from __future__ import annotations

from pathlib import Path

__all__ = ["folder_text"]


def folder_text(folder: str | Path) -> str:
    """`folder` with exactly one trailing slash (``results`` and ``results/`` both print ``results/``)."""
    text = str(Path(folder))
    return text if text.endswith("/") else text + "/"
