"""The shipped configs, installed as the package ``agents.configs`` (see setup.py).

Found through :data:`agents.paths.CONFIG_DIR` (``importlib.resources``) and by name with
:func:`agents.paths.resolve_config`, from any working directory.
"""
