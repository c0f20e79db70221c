"""Helpers shared by the CLI commands."""

from __future__ import annotations


def resolve_data_file(arg: str) -> str:
    """A path as given, or, when it does not exist, the shipped file of that relative path."""
    from planshape.resources import resolve

    return str(resolve(arg))
