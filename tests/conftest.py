"""Shared test settings: ``ROOT`` is the project checkout (configs/, benchmarks/, tests/data/)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
