"""Packages: everything under predef_env/ and agents/, plus the checkout's configs/ as the
package ``agents.configs`` (package data found by importlib.resources; see agents/paths.py)
with its sub-packages (``agents.configs.zoo``: rl_zoo3's ``--conf-file`` by module name).

The metadata lives in pyproject.toml; only the package list needs code (a folder outside
agents/ mapped into it, which ``[tool.setuptools.packages.find]`` cannot express).
"""

from setuptools import find_packages, setup

setup(packages=find_packages(include=["predef_env", "predef_env.*", "agents", "agents.*"])
      + ["agents.configs"] + [f"agents.configs.{p}" for p in find_packages("configs")],
      package_dir={"agents.configs": "configs"})
