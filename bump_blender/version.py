"""The package's one version: pyproject.toml reads it from here (``[tool.setuptools.dynamic]``),
the commands print it (``--version``) and tests/core/test_cli_messages.py holds
blender_manifest.toml's to it."""

__version__ = "0.1.0"


def version_line(prog: str) -> str:
    """What ``prog --version`` prints."""
    return f"{prog} (bump_blender) {__version__}"
